#include "vemx/ros2_backend/emulator.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "dds.hpp"
#include "messages.hpp"
#include "nav2_server.hpp"
#include "vemx/common/errors.hpp"
#include "view_publisher.hpp"

namespace vemx::ros2 {

namespace {
// TurtleBot3's frames (turtlebot3_description), and SLAM's map frame.
constexpr char kMapFrame[] = "map";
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
  Impl(robot::Robot& r, EmulatorConfig c, GoalBehaviour* behaviour, MapBuilder* mapper)
      : robot(r),
        config(c),
        nav2_behaviour(behaviour),
        slam(mapper),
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
    if (nav2_behaviour) {
      require(config.nav2_feedback_hz > 0 && std::isfinite(config.nav2_feedback_hz), "nav2_feedback_hz", "must be a positive rate");
      nav2_server.emplace(participant, config.ros_namespace, config.nav2_action, slam ? kMapFrame : kOdomFrame);
    }
    if (slam) {
      require(config.map_period_s > 0 && std::isfinite(config.map_period_s), "map_period_s", "must be a positive period");
      require(config.odom_scale_error >= 0 && config.odom_yaw_error_radpm >= 0, "odom_scale_error", "errors are standard deviations, >= 0");
      std::mt19937_64 rng(config.slam_seed);
      std::normal_distribution<double> normal;
      scale_error = config.odom_scale_error * normal(rng);
      yaw_error_radpm = config.odom_yaw_error_radpm * normal(rng);
      map_writer.emplace(participant, nav_msgs_msg_dds__OccupancyGrid__desc, dds::topic_name(config.ros_namespace, "map"), dds::kLatchedQos);
    }
  }

  /// The odometry's pose: the true motion since the last step, in the robot's frame, with the drawn errors.
  robot::Pose2 drifted_odometry(const robot::Pose2& truth) {
    if (!last_truth) {
      last_truth = truth;
      odom_pose = truth;  // odom starts where the robot is, as map does
      return odom_pose;
    }
    const double c = std::cos(last_truth->yaw_rad), s_ = std::sin(last_truth->yaw_rad);
    const double dx = truth.x_m - last_truth->x_m, dy = truth.y_m - last_truth->y_m;
    const double forward = c * dx + s_ * dy, left = -s_ * dx + c * dy;
    const double dyaw = robot::normalize_angle(truth.yaw_rad - last_truth->yaw_rad);
    const double ds = std::hypot(forward, left) * (1.0 + scale_error);
    const double heading = std::atan2(left, forward);
    odom_pose.x_m += ds * std::cos(odom_pose.yaw_rad + heading);
    odom_pose.y_m += ds * std::sin(odom_pose.yaw_rad + heading);
    odom_pose.yaw_rad = robot::normalize_angle(odom_pose.yaw_rad + dyaw + yaw_error_radpm * ds);
    last_truth = truth;
    return odom_pose;
  }

  /// map -> odom: the transform that puts the drifted odometry back on the true pose (truth * odom^-1).
  void publish_map_to_odom(const msg::Time& stamp, const robot::Pose2& truth, const robot::Pose2& odom_p) {
    const double yaw = robot::normalize_angle(truth.yaw_rad - odom_p.yaw_rad);
    const double x = truth.x_m - (std::cos(yaw) * odom_p.x_m - std::sin(yaw) * odom_p.y_m);
    const double y = truth.y_m - (std::sin(yaw) * odom_p.x_m + std::cos(yaw) * odom_p.y_m);
    msg::TransformStamped t = transform(stamp, kMapFrame, kOdomFrame, x, y, 0, yaw);
    tf.write(msg::TFMessage{{1, 1, &t, false}});
  }

  void publish_map(const msg::Time& stamp) {
    const robot::MapGrid g = slam->map();
    map_writer->write(grid_message({g.resolution_m, g.width, g.height, g.origin.x, g.origin.y, g.cells}, {stamp, c_text(kMapFrame)}));
  }

  /// Nav2's step: requests answered, a new goal started, the running one driven to (and its feedback), its
  /// end.
  void drive_goal(const msg::Time& stamp, const robot::Observation& obs, double t) {
    if (const std::optional<Nav2Server::AcceptedGoal> goal = nav2_server->serve(stamp)) {
      nav2_behaviour->start(goal->pose, obs);
      goal_started_s = last_goal_step_s = t;
      next_feedback_s = t;
    }
    if (nav2_server->take_canceled()) robot.command({});
    if (!nav2_server->running()) return;
    const GoalBehaviour::Step step = nav2_behaviour->step(obs, std::max(1e-3, t - last_goal_step_s));
    last_goal_step_s = t;
    if (step.state != GoalBehaviour::State::driving) {
      robot.command({});
      nav2_server->finish(step.state == GoalBehaviour::State::succeeded ? action::kSucceeded : action::kAborted);
      return;
    }
    robot.command(step.command);
    if (t >= next_feedback_s - 1e-9) {
      nav2_server->feedback(obs.odom_pose, step.distance_remaining_m, step.recoveries, t - goal_started_s, stamp);
      next_feedback_s += 1.0 / config.nav2_feedback_hz;
    }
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
    const robot::Pose2 pose = slam ? drifted_odometry(obs.odom_pose) : obs.odom_pose;
    msg::Odometry o{};
    o.header = {stamp, c_text(kOdomFrame)};
    o.child_frame_id = c_text(kFootprintFrame);
    o.pose.pose = to_pose_msg(pose);
    o.twist.twist.linear.x = obs.twist.linear_mps;
    o.twist.twist.angular.z = obs.twist.angular_radps;
    odom.write(o);
    msg::TransformStamped t = transform(stamp, kOdomFrame, kFootprintFrame, pose.x_m, pose.y_m, 0, pose.yaw_rad);
    tf.write(msg::TFMessage{{1, 1, &t, false}});
    if (slam) publish_map_to_odom(stamp, obs.odom_pose, pose);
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

  /// The latest command heard, if any (the firmware keeps the last one); heard but not obeyed while Nav2
  /// drives to a goal.
  void take_commands(EmulatorStats& stats, bool obey) {
    auto apply = [&](const msg::Twist& t) {
      ++stats.commands;
      if (obey) robot.command({t.linear.x, t.angular.z});
    };
    if (twist) twist->take(apply);
    if (twist_stamped) twist_stamped->take([&](const msg::TwistStamped& t) { apply(t.twist); });
  }

  robot::Robot& robot;
  const EmulatorConfig config;
  GoalBehaviour* const nav2_behaviour;
  MapBuilder* const slam;
  dds::Participant participant;
  dds::Writer<msg::LaserScan> scan;
  dds::Writer<msg::Odometry> odom;
  dds::Writer<msg::Image> image;
  dds::Writer<msg::TFMessage> tf, tf_static;
  dds::Writer<msg::Clock> clock;
  std::optional<dds::Reader<msg::Twist>> twist;
  std::optional<dds::Reader<msg::TwistStamped>> twist_stamped;
  std::optional<Nav2Server> nav2_server;
  // SLAM: the odometry's drawn errors, its pose, the map.
  double scale_error = 0.0, yaw_error_radpm = 0.0;
  std::optional<robot::Pose2> last_truth;
  robot::Pose2 odom_pose;
  std::optional<dds::Writer<msg::OccupancyGrid>> map_writer;
  double goal_started_s = 0.0, last_goal_step_s = 0.0, next_feedback_s = 0.0;
};

RobotEmulator::RobotEmulator(robot::Robot& robot, EmulatorConfig config, GoalBehaviour* nav2, MapBuilder* slam)
    : impl_(std::make_unique<Impl>(robot, std::move(config), nav2, slam)) {}
RobotEmulator::~RobotEmulator() = default;
int RobotEmulator::domain() const { return impl_->participant.domain(); }

EmulatorStats RobotEmulator::run(const std::atomic<bool>& stop, double duration_s) {
  Impl& s = *impl_;
  EmulatorStats stats;
  const auto wall_start = std::chrono::steady_clock::now();
  const double t_start = s.robot.now_s();
  s.publish_static(dds::to_time(t_start));
  double next_scan = t_start, next_image = t_start, next_map = t_start;
  while (!stop) {
    s.take_commands(stats, !(s.nav2_server && s.nav2_server->running()));  // Nav2's goal before cmd_vel
    const robot::Observation obs = s.robot.observe();
    const double t = obs.stamp_s;
    const msg::Time stamp = dds::to_time(t);
    if (s.nav2_server) s.drive_goal(stamp, obs, t);
    s.clock.write(msg::Clock{stamp});
    s.publish_pose(stamp, obs);
    if (t >= next_scan - 1e-9) {
      if (s.slam) s.slam->insert(obs.scan, obs.odom_pose);
      s.publish_scan(stamp, obs.scan);
      ++stats.scans;
      next_scan += 1.0 / s.config.scan_hz;
    }
    if (s.slam && t >= next_map - 1e-9) {
      s.publish_map(stamp);
      ++stats.maps;
      next_map += s.config.map_period_s;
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
  if (s.slam && s.last_truth) stats.odom_error_m = std::hypot(s.odom_pose.x_m - s.last_truth->x_m, s.odom_pose.y_m - s.last_truth->y_m);
  if (s.nav2_server) {
    const Nav2Server::Counts& c = s.nav2_server->counts();
    stats.goals = c.received;
    stats.goals_rejected = c.rejected;
    stats.goals_succeeded = c.succeeded;
    stats.goals_aborted = c.aborted;
    stats.goals_canceled = c.canceled;
    stats.goals_preempted = c.preempted;
    stats.feedback = c.feedback;
  }
  return stats;
}

}  // namespace vemx::ros2
