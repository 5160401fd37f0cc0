#include "vemx/ros2_backend/emulator.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <thread>

#include "dds.hpp"
#include "messages.hpp"
#include "vemx/common/errors.hpp"

namespace vemx::ros2 {

namespace {
// TurtleBot3's frames (turtlebot3_description).
constexpr char kOdomFrame[] = "odom";
constexpr char kFootprintFrame[] = "base_footprint";
constexpr char kBaseFrame[] = "base_link";
constexpr char kScanFrame[] = "base_scan";
constexpr char kCameraFrame[] = "camera_link";
constexpr double kBaseHeight_m = 0.010;  // base_footprint -> base_link

char* c_text(const char* s) { return const_cast<char*>(s); }

msg::TransformStamped transform(const msg::Time& stamp, const char* parent, const char* child, double x, double y, double z, double yaw) {
  msg::TransformStamped t{};
  t.header = {stamp, c_text(parent)};
  t.child_frame_id = c_text(child);
  t.transform.translation = {x, y, z};
  t.transform.rotation = yaw_quaternion(yaw);
  return t;
}
}  // namespace

struct RobotEmulator::Impl {
  Impl(robot::Robot& r, EmulatorConfig c)
      : robot(r),
        config(c),
        participant(config.domain_id),
        scan(participant, sensor_msgs_msg_dds__LaserScan__desc, dds::topic_name(config.ros_namespace, "scan"), dds::kSensorQos),
        odom(participant, nav_msgs_msg_dds__Odometry__desc, dds::topic_name(config.ros_namespace, "odom"), dds::kDefaultQos),
        image(participant, sensor_msgs_msg_dds__Image__desc, dds::topic_name(config.ros_namespace, "camera/image_raw"), dds::kSensorQos),
        tf(participant, tf2_msgs_msg_dds__TFMessage__desc, dds::topic_name("", "/tf"), dds::Qos{true, false, 100}),
        tf_static(participant, tf2_msgs_msg_dds__TFMessage__desc, dds::topic_name("", "/tf_static"), dds::kLatchedQos),
        clock(participant, rosgraph_msgs_msg_dds__Clock__desc, dds::topic_name("", "/clock"), dds::kSensorQos) {
    require(config.rate > 0 && std::isfinite(config.rate), "rate", "must be a positive real-time factor");
    require(config.step_s > 0 && config.step_s <= 0.1, "step_s", "must be in (0, 0.1] s");
    require(config.scan_hz > 0 && config.camera_hz > 0, "scan_hz", "sensor rates must be positive");
    const std::string cmd = dds::topic_name(config.ros_namespace, "cmd_vel");
    if (config.cmd_vel_stamped)
      twist_stamped.emplace(participant, geometry_msgs_msg_dds__TwistStamped__desc, cmd, dds::kDefaultQos);
    else
      twist.emplace(participant, geometry_msgs_msg_dds__Twist__desc, cmd, dds::kDefaultQos);
  }

  void publish_static(const msg::Time& stamp) {
    msg::TransformStamped t[3] = {
        transform(stamp, kFootprintFrame, kBaseFrame, 0, 0, kBaseHeight_m, 0),
        transform(stamp, kBaseFrame, kScanFrame, 0, 0, config.laser_height_m, 0),
        transform(stamp, kBaseFrame, kCameraFrame, config.camera_forward_m, 0, config.camera_height_m, 0),
    };
    tf_static.write(msg::TFMessage{{3, 3, t, false}});
  }

  void publish_pose(const msg::Time& stamp, const robot::Observation& obs) {
    msg::Odometry o{};
    o.header = {stamp, c_text(kOdomFrame)};
    o.child_frame_id = c_text(kFootprintFrame);
    o.pose.pose = to_pose_msg(obs.odom_pose);
    o.twist.twist.linear.x = obs.twist.linear_mps;
    o.twist.twist.angular.z = obs.twist.angular_radps;
    odom.write(o);
    msg::TransformStamped t = transform(stamp, kOdomFrame, kFootprintFrame, obs.odom_pose.x_m, obs.odom_pose.y_m, 0, obs.odom_pose.yaw_rad);
    tf.write(msg::TFMessage{{1, 1, &t, false}});
  }

  void publish_scan(const msg::Time& stamp, const robot::LaserScan& s) {
    msg::LaserScan m{};
    m.header = {stamp, c_text(kScanFrame)};
    const std::size_t n = s.ranges_m.size();
    m.angle_min = float(s.angle_min_rad);
    m.angle_increment = float(s.angle_increment_rad);
    m.angle_max = float(s.angle_min_rad + s.angle_increment_rad * double(n == 0 ? 0 : n - 1));
    m.scan_time = float(1.0 / config.scan_hz);
    m.time_increment = n ? m.scan_time / float(n) : 0.0f;
    m.range_min = float(s.range_min_m);
    m.range_max = float(s.range_max_m);
    m.ranges = dds::sequence_of<dds_sequence_float>(s.ranges_m);
    m.intensities = dds_sequence_float{0, 0, nullptr, false};
    scan.write(m);
  }

  void publish_image(const msg::Time& stamp, const robot::Image& frame) {
    msg::Image m{};
    m.header = {stamp, c_text(kCameraFrame)};
    m.height = std::uint32_t(frame.height);
    m.width = std::uint32_t(frame.width);
    m.encoding = c_text(frame.channels == 3 ? "rgb8" : "mono8");
    m.is_bigendian = 0;
    m.step = std::uint32_t(frame.width * frame.channels);
    m.data = dds::sequence_of<dds_sequence_uint8>(frame.pixels);
    image.write(m);
  }

  /// The latest command heard, if any (the firmware keeps the last one).
  void take_commands(EmulatorStats& stats) {
    auto apply = [&](const msg::Twist& t) {
      ++stats.commands;
      robot.command({t.linear.x, t.angular.z});
    };
    if (twist) twist->take(apply);
    if (twist_stamped) twist_stamped->take([&](const msg::TwistStamped& t) { apply(t.twist); });
  }

  robot::Robot& robot;
  const EmulatorConfig config;
  dds::Participant participant;
  dds::Writer<msg::LaserScan> scan;
  dds::Writer<msg::Odometry> odom;
  dds::Writer<msg::Image> image;
  dds::Writer<msg::TFMessage> tf, tf_static;
  dds::Writer<msg::Clock> clock;
  std::optional<dds::Reader<msg::Twist>> twist;
  std::optional<dds::Reader<msg::TwistStamped>> twist_stamped;
};

RobotEmulator::RobotEmulator(robot::Robot& robot, EmulatorConfig config) : impl_(std::make_unique<Impl>(robot, std::move(config))) {}
RobotEmulator::~RobotEmulator() = default;
int RobotEmulator::domain() const { return impl_->participant.domain(); }

EmulatorStats RobotEmulator::run(const std::atomic<bool>& stop, double duration_s) {
  Impl& s = *impl_;
  EmulatorStats stats;
  const auto wall_start = std::chrono::steady_clock::now();
  const double t_start = s.robot.now_s();
  s.publish_static(dds::to_time(t_start));
  double next_scan = t_start, next_image = t_start;
  while (!stop) {
    s.take_commands(stats);
    const robot::Observation obs = s.robot.observe();
    const double t = obs.stamp_s;
    const msg::Time stamp = dds::to_time(t);
    s.clock.write(msg::Clock{stamp});
    s.publish_pose(stamp, obs);
    if (t >= next_scan - 1e-9) {
      s.publish_scan(stamp, obs.scan);
      ++stats.scans;
      next_scan += 1.0 / s.config.scan_hz;
    }
    if (t >= next_image - 1e-9 && !obs.image.pixels.empty()) {
      s.publish_image(stamp, obs.image);
      ++stats.images;
      next_image += 1.0 / s.config.camera_hz;
    }
    ++stats.steps;
    stats.robot_time_s = t - t_start;
    stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (stats.robot_time_s >= duration_s) break;
    s.robot.advance(s.config.step_s);
    // Robot time runs at `rate`: wait for the wall clock to catch up (a slow machine simply falls behind).
    const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>((s.robot.now_s() - t_start) / s.config.rate));
    std::this_thread::sleep_until(due);
  }
  stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return stats;
}

}  // namespace vemx::ros2
