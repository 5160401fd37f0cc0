#pragma once
// Pure-pursuit path follower within the robot's speed and acceleration limits. It stops short of
// anything the laser shows close ahead and reports itself blocked, so the caller can recover.

#include <tuple>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/path_search.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::planner {

struct FollowerConfig {
  double lookahead_m = 0.35;
  double goal_tolerance_m = 0.15;
  double rotate_in_place_rad = 0.8;  ///< heading error above which the robot turns on the spot
  double angular_gain = 2.5;         ///< turn rate per radian of heading error while turning on the spot
  double stop_distance_m = 0.1;      ///< free space kept between the robot's edge and anything ahead
  /// The fastest the follower turns the robot, below the robot's own limit (the Burger's 2.84 rad/s); 0: the
  /// robot's limit. The paper's navigation (its DWA planner's configuration) allowed 0.5 rad/s.
  double max_turn_radps = 0.0;

  /// The settable fields (DESIGN.md §5).
  static constexpr auto fields() {
    using S = FollowerConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("lookahead_m", &S::lookahead_m, "m", positive(), "pure-pursuit lookahead"),
        number("goal_tolerance_m", &S::goal_tolerance_m, "m", positive(), "the goal counts as reached this close"),
        number("rotate_in_place_rad", &S::rotate_in_place_rad, "rad", non_negative().finite_only(),
               "heading error above which the robot turns on the spot"),
        number("angular_gain", &S::angular_gain, "1/s", positive().finite_only(), "turn rate per radian of heading error"),
        number("stop_distance_m", &S::stop_distance_m, "m", non_negative().finite_only(), "free space kept ahead of the robot's edge"),
        number("max_turn_radps", &S::max_turn_radps, "rad/s", non_negative().finite_only(),
               "the fastest the follower turns, below the robot's own limit; 0: the robot's limit (the paper's navigation: 0.5)"),
    };
  }
};

class PathFollower {
 public:
  /// The robot's limits with the follower's turn limit applied.
  static robot::MotionLimits turn_limited(robot::MotionLimits limits, const FollowerConfig& config) {
    if (config.max_turn_radps > 0.0 && config.max_turn_radps < limits.max_angular_radps) limits.max_angular_radps = config.max_turn_radps;
    return limits;
  }

  PathFollower(FollowerConfig config, robot::MotionLimits limits) : config_(config), limits_(turn_limited(limits, config)) {}

  void set_path(Path path);
  void clear();
  bool has_path() const { return !path_.points.empty(); }
  const Path& path() const { return path_; }
  bool reached(const robot::Pose2& pose) const;
  /// True when the last command was held back by an obstacle ahead.
  bool blocked() const { return blocked_; }
  /// The command for one control period of `dt_s`, changing the last one no faster than the limits allow.
  robot::Twist compute(const robot::Pose2& pose, const robot::LaserScan& scan, double dt_s);
  /// Turns on the spot or backs off (recovery), within the same limits.
  robot::Twist direct(robot::Twist wanted, double dt_s);

 private:
  FollowerConfig config_;
  robot::MotionLimits limits_;
  Path path_;
  std::size_t progress_ = 0;  ///< index of the path point nearest the robot so far (never moves back)
  robot::Twist last_;
  bool blocked_ = false;
};

/// Whether the laser shows something within `distance_m` ahead of a robot of `radius_m`, in the strip it sweeps.
bool obstacle_ahead(const robot::LaserScan& scan, double radius_m, double distance_m);
/// Shortest laser range in the sector [center - half_angle, center + half_angle] of the robot frame.
double min_range_in_sector(const robot::LaserScan& scan, double center_rad, double half_angle_rad);

}  // namespace vemx::planner
