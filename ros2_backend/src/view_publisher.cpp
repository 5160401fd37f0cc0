#include "view_publisher.hpp"

#include <algorithm>

namespace vemx::ros2 {

msg::OccupancyGrid grid_message(const GridView& grid, const msg::Header& header) {
  msg::OccupancyGrid m{};
  m.header = header;
  m.info.map_load_time = header.stamp;
  m.info.resolution = float(grid.resolution_m);
  m.info.width = std::uint32_t(grid.width);
  m.info.height = std::uint32_t(grid.height);
  m.info.origin = to_pose_msg({grid.origin_x_m, grid.origin_y_m, 0.0});
  m.data = dds::sequence_of<dds_sequence_int8>(grid.cells);
  return m;
}

std::vector<msg::Marker> frontier_markers(const std::vector<FrontierView>& frontiers, std::size_t previous, const msg::Header& header) {
  static constexpr char kNamespace[] = "vemx_frontiers";
  static constexpr char kEmpty[] = "";
  double strongest = 0.0;
  for (const FrontierView& f : frontiers) strongest = std::max(strongest, f.bonus);
  const std::size_t count = std::max(frontiers.size(), previous);
  std::vector<msg::Marker> markers(count);
  for (std::size_t i = 0; i < count; ++i) {
    msg::Marker& m = markers[i];
    m = msg::Marker{};
    m.header = header;
    m.ns = const_cast<char*>(kNamespace);
    m.id = std::int32_t(i);
    m.type = 2;  // SPHERE
    m.texture_resource = m.text = m.mesh_resource = m.mesh_file.filename = m.texture.format = const_cast<char*>(kEmpty);
    m.texture.header = m.header;
    if (i >= frontiers.size()) {
      m.action = 2;  // DELETE: a frontier of the previous set that is gone
      m.pose.orientation.w = 1.0;
      continue;
    }
    const FrontierView& f = frontiers[i];
    m.action = 0;  // ADD (or modify)
    m.pose = to_pose_msg({f.x_m, f.y_m, 0.0});
    m.scale = {0.25, 0.25, 0.25};
    const double strength = strongest > 0.0 ? f.bonus / strongest : 0.0;  // red with a bonus, grey without
    m.color = f.bonus > 0.0 ? msg::ColorRGBA{1.0f, float(0.6 * (1.0 - strength)), float(0.6 * (1.0 - strength)), 0.9f}
                            : msg::ColorRGBA{0.6f, 0.6f, 0.6f, 0.7f};
  }
  return markers;
}

DdsViewPublisher::DdsViewPublisher(dds::Participant& participant, const Ros2Config& config, std::function<std::string()> frame,
                                   std::function<msg::Time()> stamp)
    : frame_(std::move(frame)),
      stamp_(std::move(stamp)),
      map_(participant, nav_msgs_msg_dds__OccupancyGrid__desc, dds::topic_name(config.ros_namespace, config.topics.map), dds::kLatchedQos),
      path_(participant, nav_msgs_msg_dds__Path__desc, dds::topic_name(config.ros_namespace, config.topics.path), dds::kDefaultQos),
      frontiers_(participant, visualization_msgs_msg_dds__MarkerArray__desc, dds::topic_name(config.ros_namespace, config.topics.frontiers),
                 dds::kDefaultQos),
      goal_(participant, geometry_msgs_msg_dds__PoseStamped__desc, dds::topic_name(config.ros_namespace, config.topics.goal), dds::kDefaultQos),
      ssim_(participant, std_msgs_msg_dds__Float32__desc, dds::topic_name(config.ros_namespace, config.topics.ssim), dds::kDefaultQos) {}

msg::Header DdsViewPublisher::header(const std::string& frame) const { return {stamp_(), const_cast<char*>(frame.c_str())}; }

void DdsViewPublisher::publish_map(const GridView& grid) {
  const std::string frame = frame_();
  map_.write(grid_message(grid, header(frame)));
}

void DdsViewPublisher::publish_path(const std::vector<robot::Pose2>& path) {
  const std::string frame = frame_();
  std::vector<msg::PoseStamped> poses(path.size());
  const msg::Header h = header(frame);
  for (std::size_t i = 0; i < path.size(); ++i) poses[i] = {h, to_pose_msg(path[i])};
  msg::Path m{h, dds::sequence_of<dds_sequence_geometry_msgs_msg_dds__PoseStamped_>(poses)};
  path_.write(m);
}

void DdsViewPublisher::publish_frontiers(const std::vector<FrontierView>& frontiers) {
  const std::string frame = frame_();
  std::vector<msg::Marker> markers = frontier_markers(frontiers, frontier_markers_, header(frame));
  frontier_markers_ = frontiers.size();
  frontiers_.write(msg::MarkerArray{dds::sequence_of<dds_sequence_visualization_msgs_msg_dds__Marker_>(markers)});
}

void DdsViewPublisher::publish_goal(const robot::Pose2& goal) {
  const std::string frame = frame_();
  const msg::PoseStamped m{header(frame), to_pose_msg(goal)};
  goal_.write(m);
}

void DdsViewPublisher::publish_ssim(double ssim) { ssim_.write(msg::Float32{float(ssim)}); }

}  // namespace vemx::ros2
