#include "vemx/planner/follower.hpp"

#include <algorithm>
#include <cmath>

namespace vemx::planner {

namespace {
double approach(double current, double target, double max_change) { return current + std::clamp(target - current, -max_change, max_change); }
}  // namespace

double min_range_in_sector(const robot::LaserScan& scan, double center_rad, double half_angle_rad) {
  double best = INFINITY;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    if (std::abs(robot::normalize_angle(scan.angle_of(i) - center_rad)) > half_angle_rad) continue;
    const float r = scan.ranges_m[i];
    if (std::isnan(r)) continue;
    best = std::min(best, std::isinf(r) && r < 0 ? scan.range_min_m : double(r));  // -inf: closer than range_min
  }
  return best;
}

bool obstacle_ahead(const robot::LaserScan& scan, double radius_m, double distance_m) {
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    float r = scan.ranges_m[i];
    if (std::isnan(r) || (std::isinf(r) && r > 0)) continue;
    if (std::isinf(r)) r = float(scan.range_min_m);  // -inf: closer than the laser can measure
    const double a = scan.angle_of(i), x = r * std::cos(a), y = r * std::sin(a);
    if (x > 0.0 && x < radius_m + distance_m && std::abs(y) < radius_m + 0.02) return true;
  }
  return false;
}

void PathFollower::set_path(Path path) {
  path_ = std::move(path);
  progress_ = 0;
}

void PathFollower::clear() {
  path_ = {};
  progress_ = 0;
}

bool PathFollower::reached(const robot::Pose2& pose) const {
  if (path_.points.empty()) return false;
  const Point2 goal = path_.points.back();
  return std::hypot(goal.x - pose.x_m, goal.y - pose.y_m) <= config_.goal_tolerance_m;
}

robot::Twist PathFollower::direct(robot::Twist wanted, double dt_s) {
  last_.linear_mps = approach(last_.linear_mps, std::clamp(wanted.linear_mps, -limits_.max_linear_mps, limits_.max_linear_mps),
                              limits_.max_linear_accel_mps2 * dt_s);
  last_.angular_radps = approach(last_.angular_radps, std::clamp(wanted.angular_radps, -limits_.max_angular_radps, limits_.max_angular_radps),
                                 limits_.max_angular_accel_radps2 * dt_s);
  return last_;
}

robot::Twist PathFollower::compute(const robot::Pose2& pose, const robot::LaserScan& scan, double dt_s) {
  blocked_ = false;
  if (path_.points.empty() || reached(pose)) return direct({}, dt_s);

  // Advance along the path to the point nearest the robot, then look ahead from there.
  const auto dist = [&](const Point2& p) { return std::hypot(p.x - pose.x_m, p.y - pose.y_m); };
  for (std::size_t i = progress_; i < path_.points.size() && i < progress_ + 40; ++i)
    if (dist(path_.points[i]) < dist(path_.points[progress_])) progress_ = i;
  std::size_t target = progress_;
  while (target + 1 < path_.points.size() && dist(path_.points[target]) < config_.lookahead_m) ++target;
  const Point2 aim = path_.points[target];

  const double heading_error = robot::normalize_angle(std::atan2(aim.y - pose.y_m, aim.x - pose.x_m) - pose.yaw_rad);
  robot::Twist wanted;
  if (std::abs(heading_error) > config_.rotate_in_place_rad) {
    wanted.angular_radps = std::clamp(config_.angular_gain * heading_error, -limits_.max_angular_radps, limits_.max_angular_radps);
  } else {
    // Pure pursuit: curvature 2 sin(alpha) / L, slower in sharp turns and near the goal.
    const double lookahead = std::max(dist(aim), 1e-3);
    const double curvature = 2.0 * std::sin(heading_error) / lookahead;
    const double to_goal = dist(path_.points.back());
    double v = limits_.max_linear_mps * (1.0 - 0.7 * std::abs(heading_error) / config_.rotate_in_place_rad);
    v = std::min(v, std::max(0.03, to_goal));
    double w = v * curvature;
    if (std::abs(w) > limits_.max_angular_radps) {
      v *= limits_.max_angular_radps / std::abs(w);
      w = std::copysign(limits_.max_angular_radps, w);
    }
    wanted = {v, w};
    // Keep clear of what the laser sees in the corridor the robot sweeps ahead, moving actors included.
    if (obstacle_ahead(scan, limits_.radius_m, config_.stop_distance_m)) {
      wanted.linear_mps = 0.0;
      blocked_ = true;
    }
  }
  return direct(wanted, dt_s);
}

}  // namespace vemx::planner
