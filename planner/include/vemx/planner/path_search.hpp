#pragma once
// Shortest paths on a costmap, 8-connected: Dijkstra from the robot (distances to everything, for
// frontier costs measured along the grid) and A* to one goal (octile heuristic, optimal).

#include <optional>
#include <vector>

#include "vemx/planner/costmap.hpp"

namespace vemx::planner {

struct Path {
  std::vector<Point2> points;  ///< cell centres from start to goal
  double cost = 0.0;           ///< metres weighted by the cells' cost multipliers
  double length_m = 0.0;
};

/// Path cost from `start` to every cell (infinity where unreachable).
struct DistanceField {
  std::vector<float> cost;
  std::size_t start = 0;  ///< index of the start cell
  bool reached(const OccupancyGrid& grid, Cell c) const { return grid.contains(c) && cost[grid.index(c)] < kUnreached; }
  static constexpr float kUnreached = std::numeric_limits<float>::infinity();
};

DistanceField dijkstra(const Costmap& costmap, Cell start);
/// The shortest path to `goal` read off a Dijkstra distance field (no second search); nullopt where unreached.
std::optional<Path> path_to(const Costmap& costmap, const DistanceField& field, Cell goal);
std::optional<Path> astar(const Costmap& costmap, Cell start, Cell goal);

}  // namespace vemx::planner
