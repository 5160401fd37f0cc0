#pragma once
// Any vemx robot (the simulated TurtleBot3, in practice) published over DDS exactly as a real TurtleBot3
// with rmw_cyclonedds_cpp would: for tests, rehearsal and the lockstep comparison. It publishes
// scan (best effort, 360 beams), odom and /tf odom -> base_footprint, /tf_static to base_link, the laser and
// camera frames, camera/image_raw and /clock; it obeys cmd_vel (Twist or TwistStamped), keeping the last
// command as the robot's firmware does. Robot time runs at `rate` times real time.

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "vemx/robot/robot.hpp"

namespace vemx::ros2 {

struct EmulatorConfig {
  int domain_id = -1;  ///< -1: ROS_DOMAIN_ID, else 0
  std::string ros_namespace;
  double rate = 1.0;             ///< robot seconds per wall second; the clock follows it
  bool cmd_vel_stamped = false;  ///< listen for TwistStamped (Jazzy) instead of Twist (Humble)
  double step_s = 0.02;          ///< the robot is advanced, and odom, tf and clock published, every step (50 Hz)
  double scan_hz = 5.0;          ///< TurtleBot3's LDS-01
  double camera_hz = 10.0;
  double laser_height_m = 0.17;   ///< base_link -> base_scan (the simulator's laser is at the centre)
  double camera_forward_m = 0.1;  ///< base_link -> camera_link
  double camera_height_m = 0.1;
};

struct EmulatorStats {
  double robot_time_s = 0.0;
  double wall_time_s = 0.0;
  std::uint64_t steps = 0, scans = 0, images = 0, commands = 0;
  /// robot_time_s / wall_time_s: the rate sustained.
  double achieved_rate() const { return wall_time_s > 0 ? robot_time_s / wall_time_s : 0.0; }
};

class RobotEmulator {
 public:
  /// `robot` must outlive the emulator and be driven by nothing else.
  RobotEmulator(robot::Robot& robot, EmulatorConfig config);
  ~RobotEmulator();
  /// Runs until `stop` is set or `duration_s` of robot time has passed; the stats so far.
  EmulatorStats run(const std::atomic<bool>& stop, double duration_s = std::numeric_limits<double>::infinity());
  int domain() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::ros2
