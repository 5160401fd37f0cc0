#include "grid_navigator.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "vemx/sim_backend/sim_robot.hpp"

namespace vemx::sim::tools {

planner::OccupancyGrid world_grid(const sim::World& world, const sim::Bounds& bounds, double resolution) {
  const int w = int(std::ceil((bounds.max.x - bounds.min.x) / resolution - 1e-9));
  const int h = int(std::ceil((bounds.max.y - bounds.min.y) / resolution - 1e-9));
  planner::OccupancyGrid grid(resolution, bounds.min, w, h, planner::OccupancyGrid::unknown);
  const double robot_height_m = sim::SimConfig{}.drive.robot_height_m, half_cell = resolution / 2;
  auto blocked = [&](sim::Vec2 p) {
    for (const sim::Wall& wall : world.walls) {
      const double dx = wall.to.x - wall.from.x, dy = wall.to.y - wall.from.y, len2 = dx * dx + dy * dy;
      const double t = len2 > 0 ? std::clamp(((p.x - wall.from.x) * dx + (p.y - wall.from.y) * dy) / len2, 0.0, 1.0) : 0.0;
      if (std::hypot(p.x - wall.from.x - t * dx, p.y - wall.from.y - t * dy) <= std::max(wall.thickness_m / 2, half_cell)) return true;
    }
    for (const sim::StaticObject& object : world.objects) {
      for (const sim::Part& part : object.parts) {
        if (part.elevation_m >= robot_height_m) continue;  // a tree's crown, a screen on its stand
        const double dx = p.x - part.center.x, dy = p.y - part.center.y;
        if (part.shape == sim::ShapeKind::cylinder) {
          if (std::hypot(dx, dy) <= std::max(part.size_m[0] / 2, half_cell)) return true;
        } else {
          const double c = std::cos(part.yaw_rad), s = std::sin(part.yaw_rad);
          if (std::abs(c * dx + s * dy) <= std::max(part.size_m[0] / 2, half_cell) &&
              std::abs(-s * dx + c * dy) <= std::max(part.size_m[1] / 2, half_cell))
            return true;
        }
      }
    }
    return false;
  };
  std::vector<bool> wall(grid.cells.size());
  for (std::size_t i = 0; i < grid.cells.size(); ++i)
    if (blocked(grid.center(grid.cell_of(i)))) {
      wall[i] = true;
      grid.cells[i] = planner::OccupancyGrid::occupied;
    }
  sim::Vec2 spawn{0, 0};
  for (const sim::Vec2& v : world.spawn_polygon)
    spawn = {spawn.x + v.x / double(world.spawn_polygon.size()), spawn.y + v.y / double(world.spawn_polygon.size())};
  std::vector<planner::Cell> todo;
  if (const planner::Cell start = grid.cell_at(spawn); grid.contains(start) && !wall[grid.index(start)]) todo.push_back(start);
  while (!todo.empty()) {
    const planner::Cell c = todo.back();
    todo.pop_back();
    if (grid.at(c) == planner::OccupancyGrid::free) continue;
    grid.at(c) = planner::OccupancyGrid::free;
    for (const planner::Cell n : {planner::Cell{c.x + 1, c.y}, planner::Cell{c.x - 1, c.y}, planner::Cell{c.x, c.y + 1}, planner::Cell{c.x, c.y - 1}})
      if (grid.contains(n) && !wall[grid.index(n)] && grid.at(n) != planner::OccupancyGrid::free) todo.push_back(n);
  }
  return grid;
}

namespace {

planner::CostmapConfig for_robot(const robot::MotionLimits& limits) {
  planner::CostmapConfig c;
  c.robot_radius_m = limits.radius_m;
  c.inflation_radius_m = std::max(c.inflation_radius_m, limits.radius_m);
  return c;
}

}  // namespace

GridNavigator::GridNavigator(planner::OccupancyGrid world, const robot::MotionLimits& limits, GridNavigatorConfig config)
    : config_(config), costmap_(std::move(world), for_robot(limits)), follower_(planner::FollowerConfig{}, limits) {}

void GridNavigator::start(const robot::Pose2& goal, const robot::Observation& now) {
  goal_ = goal;
  ++goals_started_;
  goal_started_s_ = now.stamp_s;
  recoveries_ = 0;
  progress_anchor_ = now.odom_pose;
  progress_anchor_s_ = now.stamp_s;
  // A goal inside an obstacle (or its inflation) moves to the nearest traversable cell within the tolerance.
  const planner::OccupancyGrid& grid = costmap_.grid();
  const planner::Cell asked = grid.cell_at({goal.x_m, goal.y_m});
  const int reach = int(std::ceil(config_.planner_tolerance_m / grid.resolution_m));
  goal_reachable_ = false;
  double best = config_.planner_tolerance_m + 1e-9;
  for (int dy = -reach; dy <= reach; ++dy)
    for (int dx = -reach; dx <= reach; ++dx) {
      const planner::Cell c{asked.x + dx, asked.y + dy};
      const double d = std::hypot(dx, dy) * grid.resolution_m;
      if (d < best && costmap_.traversable(c)) {
        best = d;
        goal_cell_ = c;
        goal_reachable_ = true;
      }
    }
  follower_.clear();
  if (goal_reachable_) plan(now.odom_pose);
  last_plan_s_ = now.stamp_s;
}

bool GridNavigator::plan(const robot::Pose2& from) {
  std::optional<planner::Path> path = planner::astar(costmap_, costmap_.grid().cell_at({from.x_m, from.y_m}), goal_cell_);
  if (!path) return false;
  follower_.set_path(std::move(*path));
  return true;
}

double GridNavigator::remaining_m(const robot::Pose2& pose) const {
  const std::vector<planner::Point2>& points = follower_.path().points;
  if (points.empty()) return std::hypot(goal_.x_m - pose.x_m, goal_.y_m - pose.y_m);
  std::size_t nearest = 0;
  double best = 1e18;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (const double d = std::hypot(points[i].x - pose.x_m, points[i].y - pose.y_m); d < best) {
      best = d;
      nearest = i;
    }
  double length = best;
  for (std::size_t i = nearest + 1; i < points.size(); ++i) length += std::hypot(points[i].x - points[i - 1].x, points[i].y - points[i - 1].y);
  return length;
}

ros2::GoalBehaviour::Step GridNavigator::step(const robot::Observation& now, double dt_s) {
  Step s;
  s.recoveries = recoveries_;
  if (!goal_reachable_ || !follower_.has_path()) {
    s.state = State::aborted;  // no plan: the planner server fails, and so does the goal
    return s;
  }
  const robot::Pose2& pose = now.odom_pose;
  s.distance_remaining_m = remaining_m(pose);
  if (goals_started_ <= config_.abort_first_goals && now.stamp_s - goal_started_s_ > 1.0) {
    s.state = State::aborted;  // on purpose (--nav2-abort)
    return s;
  }
  const planner::Point2 goal = costmap_.grid().center(goal_cell_);
  if (std::hypot(goal.x - pose.x_m, goal.y - pose.y_m) <= config_.goal_tolerance_m) {
    s.state = State::succeeded;
    return s;
  }
  if (std::hypot(pose.x_m - progress_anchor_.x_m, pose.y_m - progress_anchor_.y_m) >= config_.progress_radius_m) {
    progress_anchor_ = pose;
    progress_anchor_s_ = now.stamp_s;
  } else if (now.stamp_s - progress_anchor_s_ > config_.progress_time_s) {  // the progress checker fails: a recovery
    s.recoveries = ++recoveries_;
    progress_anchor_ = pose;
    progress_anchor_s_ = now.stamp_s;
    if (recoveries_ > config_.max_recoveries) {
      s.state = State::aborted;
      return s;
    }
    last_plan_s_ = -1e9;  // plan again at once
  }
  if (now.stamp_s - last_plan_s_ >= config_.replan_period_s) {
    last_plan_s_ = now.stamp_s;
    if (!plan(pose)) {
      s.state = State::aborted;
      return s;
    }
  }
  s.command = follower_.compute(pose, now.scan, dt_s);
  return s;
}

}  // namespace vemx::sim::tools
