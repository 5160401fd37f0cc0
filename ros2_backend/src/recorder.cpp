#include "vemx/ros2_backend/recorder.hpp"

#include <cmath>
#include <map>
#include <stdexcept>

#include "cdr_stream.hpp"
#include "dds.hpp"
#include "messages.hpp"
#include "schemas.hpp"
#include "view_publisher.hpp"

namespace vemx::ros2 {

namespace {

// The channels, by their place in recorded_topics().
enum Topic : std::size_t { kScan, kOdom, kTf, kTfStatic, kImage, kMap, kPath, kFrontiers, kGoal, kSsim, kRooms, kTopicCount };

}  // namespace

const std::vector<RecordedTopic>& recorded_topics() {
  static const std::vector<RecordedTopic> topics = {
      {"/scan", "sensor_msgs/msg/LaserScan"},
      {"/odom", "nav_msgs/msg/Odometry"},
      {"/tf", "tf2_msgs/msg/TFMessage"},
      {"/tf_static", "tf2_msgs/msg/TFMessage"},
      {"/camera/image_raw", "sensor_msgs/msg/Image"},
      {"/map", "nav_msgs/msg/OccupancyGrid"},
      {"/vemx/path", "nav_msgs/msg/Path"},
      {"/vemx/frontiers", "visualization_msgs/msg/MarkerArray"},
      {"/vemx/goal", "geometry_msgs/msg/PoseStamped"},
      {"/vemx/ssim", "std_msgs/msg/Float32"},
      {"/vemx/rooms", "std_msgs/msg/String"},
  };
  return topics;
}

struct McapRecorder::Impl {
  mcap::Writer& writer;
  RecordingFrames frames;
  std::vector<std::uint16_t> channels{};  // by Topic
  msg::Time stamp{};
  std::uint64_t log_time_ns = 0;
  std::size_t frontier_markers = 0;
  cdr::Encoder encoder{};                      // its buffers kept from message to message
  std::vector<msg::PoseStamped> path_poses{};  // likewise the path's

  msg::Header header(const std::string& frame) const { return {stamp, const_cast<char*>(frame.c_str())}; }

  void write(Topic topic, const dds_topic_descriptor_t& type, const void* sample) {
    writer.write(channels[topic], log_time_ns, log_time_ns, encoder.encode(type, sample));
  }

  msg::TransformStamped transform(const std::string& parent, const std::string& child, double x, double y, double z, double yaw) const {
    msg::TransformStamped t{};
    t.header = header(parent);
    t.child_frame_id = const_cast<char*>(child.c_str());
    t.transform.translation = {x, y, z};
    t.transform.rotation = yaw_quaternion(yaw);
    return t;
  }
};

McapRecorder::McapRecorder(mcap::Writer& writer, RecordingFrames frames) : impl_(new Impl{writer, std::move(frames)}) {
  std::map<std::string, std::uint16_t> schemas;  // by type: /tf and /tf_static share theirs
  for (const RecordedTopic& t : recorded_topics()) {
    auto [it, added] = schemas.try_emplace(t.type, 0);
    if (added) {
      const std::string text = ros2msg_schema(t.type);
      it->second = writer.add_schema(t.type, "ros2msg", std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
    }
    impl_->channels.push_back(writer.add_channel(it->second, t.topic, "cdr"));
  }
  if (impl_->channels.size() != kTopicCount) throw std::logic_error("McapRecorder: the topic list and its channels disagree");
}

McapRecorder::~McapRecorder() = default;

void McapRecorder::set_time(double stamp_s) {
  if (!(stamp_s >= 0.0) || !std::isfinite(stamp_s)) throw std::invalid_argument("McapRecorder: a robot time before 1970 or not finite");
  impl_->stamp = dds::to_time(stamp_s);
  impl_->log_time_ns = std::uint64_t(impl_->stamp.sec) * 1000000000ull + impl_->stamp.nanosec;
}

void McapRecorder::record_static_transforms() {
  const RecordingFrames& f = impl_->frames;
  std::vector<msg::TransformStamped> transforms = {
      impl_->transform(f.footprint, f.base, 0.0, 0.0, 0.0, 0.0),
      impl_->transform(f.base, f.scan, 0.0, 0.0, f.scan_height_m, 0.0),
      impl_->transform(f.base, f.camera, f.camera_forward_m, 0.0, f.camera_height_m, 0.0),
  };
  const msg::TFMessage m{dds::sequence_of<dds_sequence_geometry_msgs_msg_dds__TransformStamped_>(transforms)};
  impl_->write(kTfStatic, tf2_msgs_msg_dds__TFMessage__desc, &m);
}

void McapRecorder::record_scan(const robot::LaserScan& scan) {
  msg::LaserScan m{};
  m.header = impl_->header(impl_->frames.scan);
  m.header.stamp = dds::to_time(scan.stamp_s);
  m.angle_min = float(scan.angle_min_rad);
  m.angle_increment = float(scan.angle_increment_rad);
  m.angle_max = float(scan.angle_min_rad + scan.angle_increment_rad * double(scan.ranges_m.empty() ? 0 : scan.ranges_m.size() - 1));
  m.range_min = float(scan.range_min_m);
  m.range_max = float(scan.range_max_m);
  m.ranges = dds::sequence_of<dds_sequence_float>(scan.ranges_m);
  impl_->write(kScan, sensor_msgs_msg_dds__LaserScan__desc, &m);
}

void McapRecorder::record_odometry(const robot::Pose2& pose, const robot::Twist& twist) {
  const RecordingFrames& f = impl_->frames;
  msg::Odometry odom{};
  odom.header = impl_->header(f.odom);
  odom.child_frame_id = const_cast<char*>(f.footprint.c_str());
  odom.pose.pose = to_pose_msg(pose);
  odom.twist.twist.linear.x = twist.linear_mps;
  odom.twist.twist.angular.z = twist.angular_radps;
  impl_->write(kOdom, nav_msgs_msg_dds__Odometry__desc, &odom);
  std::vector<msg::TransformStamped> transforms = {impl_->transform(f.odom, f.footprint, pose.x_m, pose.y_m, 0.0, pose.yaw_rad)};
  const msg::TFMessage tf{dds::sequence_of<dds_sequence_geometry_msgs_msg_dds__TransformStamped_>(transforms)};
  impl_->write(kTf, tf2_msgs_msg_dds__TFMessage__desc, &tf);
}

void McapRecorder::record_image(const robot::Image& image) {
  if (image.channels != 1 && image.channels != 3)
    throw std::invalid_argument("McapRecorder: a frame of " + std::to_string(image.channels) + " channels");
  static constexpr char kMono8[] = "mono8", kRgb8[] = "rgb8";
  msg::Image m{};
  m.header = impl_->header(impl_->frames.camera);
  m.header.stamp = dds::to_time(image.stamp_s);
  m.height = std::uint32_t(image.height);
  m.width = std::uint32_t(image.width);
  m.encoding = const_cast<char*>(image.channels == 1 ? kMono8 : kRgb8);
  m.step = std::uint32_t(image.width * image.channels);
  m.data = dds::sequence_of<dds_sequence_uint8>(image.pixels);
  impl_->write(kImage, sensor_msgs_msg_dds__Image__desc, &m);
}

void McapRecorder::record_room_event(const std::string& json) {
  const msg::String m{const_cast<char*>(json.c_str())};
  impl_->write(kRooms, std_msgs_msg_dds__String__desc, &m);
}

std::map<std::string, std::uint64_t> McapRecorder::message_counts() const {
  const mcap::Statistics& stats = impl_->writer.statistics();
  std::map<std::string, std::uint64_t> counts;
  for (std::size_t i = 0; i < kTopicCount; ++i) {
    const auto it = stats.channel_message_counts.find(impl_->channels[i]);
    counts[recorded_topics()[i].topic] = it == stats.channel_message_counts.end() ? 0 : it->second;
  }
  return counts;
}

void McapRecorder::publish_map(const GridView& grid) {
  const msg::OccupancyGrid m = grid_message(grid, impl_->header(impl_->frames.odom));
  impl_->write(kMap, nav_msgs_msg_dds__OccupancyGrid__desc, &m);
}

void McapRecorder::publish_path(const std::vector<robot::Pose2>& path) {
  const msg::Header h = impl_->header(impl_->frames.odom);
  std::vector<msg::PoseStamped>& poses = impl_->path_poses;
  poses.resize(path.size());
  for (std::size_t i = 0; i < path.size(); ++i) poses[i] = {h, to_pose_msg(path[i])};
  const msg::Path m{h, dds::sequence_of<dds_sequence_geometry_msgs_msg_dds__PoseStamped_>(poses)};
  impl_->write(kPath, nav_msgs_msg_dds__Path__desc, &m);
}

void McapRecorder::publish_frontiers(const std::vector<FrontierView>& frontiers) {
  std::vector<msg::Marker> markers = frontier_markers(frontiers, impl_->frontier_markers, impl_->header(impl_->frames.odom));
  impl_->frontier_markers = frontiers.size();
  const msg::MarkerArray m{dds::sequence_of<dds_sequence_visualization_msgs_msg_dds__Marker_>(markers)};
  impl_->write(kFrontiers, visualization_msgs_msg_dds__MarkerArray__desc, &m);
}

void McapRecorder::publish_goal(const robot::Pose2& goal) {
  const msg::PoseStamped m{impl_->header(impl_->frames.odom), to_pose_msg(goal)};
  impl_->write(kGoal, geometry_msgs_msg_dds__PoseStamped__desc, &m);
}

void McapRecorder::publish_ssim(double ssim) {
  const msg::Float32 m{float(ssim)};
  impl_->write(kSsim, std_msgs_msg_dds__Float32__desc, &m);
}

}  // namespace vemx::ros2
