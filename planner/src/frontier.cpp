#include "vemx/planner/frontier.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

namespace vemx::planner {

namespace {
constexpr int kDx4[4] = {1, -1, 0, 0};
constexpr int kDy4[4] = {0, 0, 1, -1};
}  // namespace

double frontier_cost(const Frontier& f, double resolution_m, const FrontierConfig& c) {
  return c.potential_scale * f.distance_m * resolution_m - c.gain_scale * f.size_m + c.orientation_scale * f.heading_change_rad - f.curiosity_bonus;
}

std::vector<Frontier> find_frontiers(const Costmap& costmap, const DistanceField& from_robot, const robot::Pose2& robot_pose,
                                     const FrontierConfig& config, const FrontierBonus* bonus) {
  const OccupancyGrid& grid = costmap.grid();
  const std::size_t n = grid.cells.size();
  std::vector<bool> is_frontier(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (grid.cells[i] != OccupancyGrid::unknown) continue;
    const Cell c = grid.cell_of(i);
    for (int k = 0; k < 4; ++k) {
      const Cell m{c.x + kDx4[k], c.y + kDy4[k]};
      if (grid.contains(m) && grid.at(m) == OccupancyGrid::free) {
        is_frontier[i] = true;
        break;
      }
    }
  }

  std::vector<Frontier> frontiers;
  std::vector<bool> grouped(n, false);
  std::deque<std::size_t> queue;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!is_frontier[seed] || grouped[seed]) continue;
    Frontier f;
    grouped[seed] = true;
    queue.push_back(seed);
    double sx = 0, sy = 0;
    while (!queue.empty()) {
      const std::size_t i = queue.front();
      queue.pop_front();
      const Cell c = grid.cell_of(i);
      f.cells.push_back(c);
      const Point2 p = grid.center(c);
      sx += p.x;
      sy += p.y;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Cell m{c.x + dx, c.y + dy};
          if (!grid.contains(m)) continue;
          const std::size_t j = grid.index(m);
          if (is_frontier[j] && !grouped[j]) {
            grouped[j] = true;
            queue.push_back(j);
          }
        }
    }
    f.size_m = double(f.cells.size()) * grid.resolution_m;
    if (f.size_m < config.min_frontier_size) continue;
    f.centroid = {sx / double(f.cells.size()), sy / double(f.cells.size())};

    // The frontier's distance and goal come from the reachable cells beside it.
    double best_goal = INFINITY;
    f.distance_m = INFINITY;
    for (const Cell c : f.cells) {
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Cell m{c.x + dx, c.y + dy};
          if (!from_robot.reached(grid, m) || !costmap.traversable(m)) continue;
          f.distance_m = std::min<double>(f.distance_m, from_robot.cost[grid.index(m)]);
          const Point2 p = grid.center(m);
          const double to_centroid = std::hypot(p.x - f.centroid.x, p.y - f.centroid.y);
          if (to_centroid < best_goal) {
            best_goal = to_centroid;
            f.goal = p;
            f.goal_cell = m;
          }
        }
    }
    if (!std::isfinite(f.distance_m)) continue;  // unreachable
    f.heading_change_rad = std::abs(robot::normalize_angle(std::atan2(f.goal.y - robot_pose.y_m, f.goal.x - robot_pose.x_m) - robot_pose.yaw_rad));
    if (bonus) f.curiosity_bonus = bonus->bonus(f, grid, robot_pose);
    f.cost = frontier_cost(f, grid.resolution_m, config);
    frontiers.push_back(std::move(f));
  }
  std::sort(frontiers.begin(), frontiers.end(), [](const Frontier& a, const Frontier& b) { return a.cost < b.cost; });
  return frontiers;
}

void GoalBlacklist::add(Point2 goal, double now_s) { entries_.push_back({goal, now_s + duration_s_}); }

bool GoalBlacklist::contains(Point2 p, double now_s) const {
  return std::any_of(entries_.begin(), entries_.end(),
                     [&](const Entry& e) { return e.expires_s > now_s && std::hypot(e.goal.x - p.x, e.goal.y - p.y) <= radius_m_; });
}

std::size_t GoalBlacklist::expire(double now_s) {
  std::erase_if(entries_, [&](const Entry& e) { return e.expires_s <= now_s; });
  return entries_.size();
}

}  // namespace vemx::planner
