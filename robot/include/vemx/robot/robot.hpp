#pragma once
// The one interface the explorer drives: a simulated robot (lockstep clock) or a real one (wall clock).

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
};

}  // namespace vemx::robot
