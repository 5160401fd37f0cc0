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

/// What the emulator's Nav2 does with a goal: plans and drives to it (vemx-sim's plans on the simulator's
/// own grid and drives within the robot's limits).
class GoalBehaviour {
 public:
  enum class State { driving, succeeded, aborted };
  struct Step {
    State state = State::driving;
    robot::Twist command;
    double distance_remaining_m = 0.0;  ///< along the plan
    int recoveries = 0;                 ///< since the goal began
  };
  virtual ~GoalBehaviour() = default;
  /// A new goal, in the robot's world frame (the emulator's odom: its odometry has no drift); the goal
  /// before it, if any, is over.
  virtual void start(const robot::Pose2& goal, const robot::Observation& now) = 0;
  /// One step of robot time `dt_s` towards it.
  virtual Step step(const robot::Observation& now, double dt_s) = 0;
};

/// What the emulator's SLAM maps with: every scan at the robot's true pose (vemx-sim's maps them into an
/// occupancy grid, as a SLAM node that has closed its loops would).
class MapBuilder {
 public:
  virtual ~MapBuilder() = default;
  virtual void insert(const robot::LaserScan& scan, const robot::Pose2& true_pose) = 0;
  /// The map so far: -1 unknown, 0 free, 100 occupied.
  virtual robot::MapGrid map() const = 0;
};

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
  std::string nav2_action = "navigate_to_pose";  ///< with a GoalBehaviour: the action it serves, under the namespace
  double nav2_feedback_hz = 10.0;                ///< feedback while a goal runs (robot time)
  /// With a MapBuilder: the odometry's errors, drawn once from slam_seed (normal, these standard
  /// deviations): its scale (distance driven), and its heading per metre driven.
  std::uint64_t slam_seed = 0;
  double odom_scale_error = 0.01;
  double odom_yaw_error_radpm = 0.005;
  double map_period_s = 1.0;  ///< /map is published this often (robot time), as a SLAM node's map_update_interval
};

struct EmulatorStats {
  double robot_time_s = 0.0;
  double wall_time_s = 0.0;
  std::uint64_t steps = 0, scans = 0, images = 0, commands = 0;
  /// With a GoalBehaviour: the goals received and what became of them.
  std::uint64_t maps = 0;     ///< with a MapBuilder: /map messages
  double odom_error_m = 0.0;  ///< with a MapBuilder: how far odometry had drifted from the true pose at the end
  std::uint64_t goals = 0, goals_rejected = 0, goals_succeeded = 0, goals_aborted = 0, goals_canceled = 0, goals_preempted = 0, feedback = 0;
  /// robot_time_s / wall_time_s: the rate sustained.
  double achieved_rate() const { return wall_time_s > 0 ? robot_time_s / wall_time_s : 0.0; }
};

class RobotEmulator {
 public:
  /// `robot` (and `nav2`, when given) must outlive the emulator, and the robot be driven by nothing else.
  RobotEmulator(robot::Robot& robot, EmulatorConfig config, GoalBehaviour* nav2 = nullptr, MapBuilder* slam = nullptr);
  ~RobotEmulator();
  /// Runs until `stop` is set or `duration_s` of robot time has passed; the stats so far.
  EmulatorStats run(const std::atomic<bool>& stop, double duration_s = std::numeric_limits<double>::infinity());
  int domain() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::ros2
