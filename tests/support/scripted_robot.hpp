#pragma once
// A scripted robot for controller tests: a differential drive that obeys its commands exactly (within its
// limits) in a world given as an occupancy grid (tests/support/ascii_grid.hpp), with a 360-beam laser
// ray-cast on that grid. A test scripts what a real robot does to a controller: it can hold the robot in
// place (wheels spinning, as against an obstacle the laser does not see), freeze it altogether, bump it,
// or change the world under it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "vemx/planner/grid.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::test {

class ScriptedRobot : public robot::Robot {
 public:
  ScriptedRobot(planner::OccupancyGrid world, robot::Pose2 start, double range_max_m = 3.5) : world_(std::move(world)), pose_(start) {
    scan_.angle_min_rad = 0.0;
    scan_.angle_increment_rad = 2.0 * std::numbers::pi / 360.0;
    scan_.range_max_m = range_max_m;
  }

  robot::Observation observe() override {
    robot::Observation obs;
    obs.stamp_s = now_s_;
    obs.odom_pose = pose_;
    obs.twist = moved_;
    obs.scan = cast();
    obs.bumps = bumps_;
    return obs;
  }
  void command(const robot::Twist& twist) override {
    commanded_ = {std::clamp(twist.linear_mps, -limits_.max_linear_mps, limits_.max_linear_mps),
                  std::clamp(twist.angular_radps, -limits_.max_angular_radps, limits_.max_angular_radps)};
  }
  /// Moves by the last command for `period_s` (one Euler step), unless held or frozen; the twist the next
  /// observation reports is the motion that really happened.
  void advance(double period_s) override {
    moved_ = commanded_;
    if (frozen_) moved_ = {};
    if (held_) moved_.linear_mps = 0.0;
    pose_.yaw_rad = robot::normalize_angle(pose_.yaw_rad + moved_.angular_radps * period_s);
    pose_.x_m += moved_.linear_mps * period_s * std::cos(pose_.yaw_rad);
    pose_.y_m += moved_.linear_mps * period_s * std::sin(pose_.yaw_rad);
    now_s_ += period_s;
  }
  double now_s() const override { return now_s_; }
  robot::ClockMode clock_mode() const override { return robot::ClockMode::lockstep; }
  robot::MotionLimits limits() const override { return limits_; }

  /// The wheels turn but the robot goes nowhere (it can still turn on the spot).
  void hold(bool held) { held_ = held; }
  /// Nothing moves at all.
  void freeze(bool frozen) { frozen_ = frozen; }
  /// A bumper event.
  void bump() { ++bumps_; }
  const robot::Pose2& pose() const { return pose_; }
  const robot::Twist& last_command() const { return commanded_; }
  planner::OccupancyGrid& world() { return world_; }

 private:
  robot::LaserScan cast() const {
    robot::LaserScan scan = scan_;
    scan.stamp_s = now_s_;
    scan.ranges_m.assign(360, robot::LaserScan::no_return);
    constexpr double kStep = 0.01;
    for (std::size_t i = 0; i < 360; ++i) {
      const double a = pose_.yaw_rad + scan.angle_of(i), c = std::cos(a), s = std::sin(a);
      for (double r = scan.range_min_m; r <= scan.range_max_m; r += kStep) {
        const planner::Cell cell = world_.cell_at({pose_.x_m + r * c, pose_.y_m + r * s});
        if (world_.contains(cell) && world_.at(cell) == planner::OccupancyGrid::occupied) {
          scan.ranges_m[i] = float(r);
          break;
        }
      }
    }
    return scan;
  }

  planner::OccupancyGrid world_;
  robot::Pose2 pose_;
  robot::MotionLimits limits_;
  robot::LaserScan scan_;
  robot::Twist commanded_, moved_;
  double now_s_ = 0.0;
  std::uint32_t bumps_ = 0;
  bool held_ = false, frozen_ = false;
};

}  // namespace vemx::test
