#pragma once
// The one interface the explorer drives: a simulated robot (lockstep clock) or a real one (wall clock).

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vemx/robot/navigator.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::robot {

/// How a robot's clock moves.
enum class ClockMode {
  lockstep,  ///< time advances only inside advance(); deterministic, as fast as the CPU allows
  wall,      ///< time is the wall clock; advance() waits for it
};

/// Motion limits the robot enforces on commands; planners read them to plan within them.
struct MotionLimits {
  double max_linear_mps = 0.11;           ///< the paper halved the TurtleBot3 Burger's 0.22 m/s
  double max_angular_radps = 2.84;        ///< TurtleBot3 Burger
  double max_linear_accel_mps2 = 2.5;     ///< TurtleBot3 navigation parameters (acc_lim_x)
  double max_angular_accel_radps2 = 3.2;  ///< TurtleBot3 navigation parameters (acc_lim_theta)
  double radius_m = 0.105;                ///< footprint radius of the Burger
};

/// What a robot says about itself for a trial's report: its kind, where it is reached, what it received.
struct RobotDescription {
  std::string kind;                                          ///< "sim", "ros2"
  std::vector<std::pair<std::string, std::string>> details;  ///< e.g. ("domain", "7"), ("namespace", "tb3_0")
  struct Topic {
    std::string name;  ///< as ROS 2 names it: "/scan"
    std::string type;  ///< "sensor_msgs/msg/LaserScan"
    std::uint64_t messages = 0;
    double rate_hz = 0.0;  ///< over the time the robot was driven
  };
  std::vector<Topic> topics;                      ///< the topics it heard and spoke
  std::map<std::string, std::uint64_t> rejected;  ///< messages refused, by reason ("scan: ranges ...")
};

class Robot {
 public:
  virtual ~Robot() = default;

  /// The latest sensor readings, stamped with the robot clock.
  virtual Observation observe() = 0;
  /// Sets the velocity the robot should drive at until the next command; limits are applied by the robot.
  virtual void command(const Twist& twist) = 0;
  /// Lets `period_s` of robot time pass: a lockstep robot simulates it, a wall-clock robot sleeps until then.
  virtual void advance(double period_s) = 0;
  /// The robot clock in seconds since the robot started.
  virtual double now_s() const = 0;
  virtual ClockMode clock_mode() const = 0;
  virtual MotionLimits limits() const = 0;
  /// Why the robot can no longer be driven ("sensor_timeout", "clock_jumped_back"), once it cannot; a trial
  /// that sees one ends with it as its reason.
  virtual std::optional<std::string> fault() const { return std::nullopt; }
  virtual RobotDescription describe() const { return {}; }
  /// The robot's own navigator, when it drives itself to goals (Nav2); then command() is not used and the
  /// explorer hands it goals instead. Null for a robot driven by velocity commands.
  virtual Navigator* navigator() { return nullptr; }
  /// True while exploration is paused from outside the trial (ROS 2: vemx/explore/resume false); the
  /// explorer then holds the robot still and sends no goal until it is resumed.
  virtual bool paused() const { return false; }
};

}  // namespace vemx::robot
