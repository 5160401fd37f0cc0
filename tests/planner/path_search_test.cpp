#include "vemx/planner/path_search.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../support/ascii_grid.hpp"

using namespace vemx;
using planner::Cell;

namespace {

/// Independent reference: Bellman-Ford over the same cost model (8-connected, no corner cutting, a step
/// costs its length times the mean multiplier of its two cells), traversable cells only.
std::vector<double> bellman_ford(const planner::Costmap& map, Cell start) {
  const auto& g = map.grid();
  std::vector<double> d(g.cells.size(), INFINITY);
  d[g.index(start)] = 0;
  for (bool changed = true; changed;) {
    changed = false;
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        const Cell c{x, y};
        if (!std::isfinite(d[g.index(c)])) continue;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const Cell n{x + dx, y + dy};
            if ((dx == 0 && dy == 0) || !map.traversable(n)) continue;
            if (dx != 0 && dy != 0 && (!map.traversable({x + dx, y}) || !map.traversable({x, y + dy}))) continue;
            const double step = std::hypot(dx, dy) * g.resolution_m * 0.5 * (map.multiplier(c) + map.multiplier(n));
            if (d[g.index(c)] + step < d[g.index(n)] - 1e-9) {
              d[g.index(n)] = d[g.index(c)] + step;
              changed = true;
            }
          }
      }
  }
  return d;
}

/// The cost of a path of adjacent cell centres under the same model, checking each step is a legal one.
double path_cost(const planner::Costmap& map, const planner::Path& path) {
  const auto& g = map.grid();
  double total = 0;
  for (std::size_t k = 1; k < path.points.size(); ++k) {
    const Cell a = g.cell_at(path.points[k - 1]), b = g.cell_at(path.points[k]);
    const int dx = b.x - a.x, dy = b.y - a.y;
    EXPECT_TRUE(std::abs(dx) <= 1 && std::abs(dy) <= 1 && (dx || dy)) << "not adjacent";
    if (dx && dy) {
      EXPECT_TRUE(map.traversable({a.x + dx, a.y}) && map.traversable({a.x, a.y + dy})) << "cut a corner";
    }
    total += std::hypot(dx, dy) * g.resolution_m * 0.5 * (map.multiplier(a) + map.multiplier(b));
  }
  return total;
}

planner::OccupancyGrid random_grid(std::uint32_t seed) {
  std::mt19937 rng(seed);
  planner::OccupancyGrid g(0.05, {0, 0}, 30, 24, planner::OccupancyGrid::free);
  for (int k = 0; k < 6; ++k) {  // a few wall blocks
    const int x0 = int(rng() % 26), y0 = int(rng() % 20), w = 1 + int(rng() % 4), h = 1 + int(rng() % 8);
    for (int y = y0; y < std::min(24, y0 + h); ++y)
      for (int x = x0; x < std::min(30, x0 + w); ++x) g.at({x, y}) = planner::OccupancyGrid::occupied;
  }
  return g;
}

}  // namespace

TEST(AStar, IsOptimalOnSmallGrids) {
  int compared = 0;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    const planner::Costmap map(random_grid(seed), planner::CostmapConfig{});
    const auto& g = map.grid();
    Cell start{-1, -1};
    for (int i = 0; i < int(g.cells.size()) && start.x < 0; ++i)
      if (map.traversable(g.cell_of(std::size_t(i)))) start = g.cell_of(std::size_t(i));
    ASSERT_GE(start.x, 0);
    const std::vector<double> reference = bellman_ford(map, start);
    const planner::DistanceField field = planner::dijkstra(map, start);
    for (std::size_t i = 0; i < g.cells.size(); i += 7) {
      const Cell goal = g.cell_of(i);
      if (!map.traversable(goal)) continue;
      const auto path = planner::astar(map, start, goal);
      if (!std::isfinite(reference[i])) {
        EXPECT_FALSE(path.has_value());
        continue;
      }
      ASSERT_TRUE(path.has_value());
      EXPECT_NEAR(path->cost, reference[i], 1e-4) << "seed " << seed;
      EXPECT_NEAR(field.cost[i], reference[i], 1e-4) << "Dijkstra, seed " << seed;
      // The path read off the Dijkstra field is a real path of that cost.
      const auto walked = planner::path_to(map, field, goal);
      ASSERT_TRUE(walked.has_value());
      EXPECT_NEAR(path_cost(map, *walked), reference[i], 1e-3) << "seed " << seed;
      EXPECT_NEAR(walked->points.front().x, g.center(start).x, 1e-12);
      ++compared;
    }
  }
  EXPECT_GT(compared, 500);
}

TEST(AStar, PathKeepsTheRobotRadiusOffWalls) {
  // A 40 x 24 cell room (2 x 1.2 m) with a block in the middle: corridors of 0.4 m above and below it.
  std::vector<std::string> rows;
  for (int r = 0; r < 24; ++r) {
    std::string row(40, r == 0 || r == 23 ? '#' : '.');
    row.front() = row.back() = '#';
    if (r >= 9 && r <= 14) std::fill(row.begin() + 12, row.begin() + 28, '#');
    rows.push_back(row);
  }
  const planner::Costmap map(test::ascii_grid(rows), planner::CostmapConfig{});
  const auto path = planner::astar(map, {5, 12}, {34, 12});
  ASSERT_TRUE(path.has_value());
  for (const auto& p : path->points) {
    const Cell c = map.grid().cell_at(p);
    EXPECT_GE(map.clearance_m(c), 0.105 + 0.05 - 1e-6) << p.x << "," << p.y;
  }
  EXPECT_GT(path->length_m, 29 * 0.05 + 0.3) << "it goes around the block";
  EXPECT_NEAR(path->points.front().x, 5.5 * 0.05, 1e-9);
  EXPECT_NEAR(path->points.back().x, 34.5 * 0.05, 1e-9);
}

TEST(AStar, RefusesGoalsInWallsOrUnknownSpace) {
  const planner::Costmap map(
      test::ascii_grid({"??????????", "#........#", "#........#", "#........#", "#........#", "#........#", "#........#", "##########"}),
      planner::CostmapConfig{});
  EXPECT_FALSE(planner::astar(map, {4, 3}, {0, 3}).has_value());
  EXPECT_FALSE(planner::astar(map, {4, 3}, {4, 7}).has_value());
  EXPECT_FALSE(planner::astar(map, {4, 3}, {40, 3}).has_value());
}

TEST(AStar, EscapesFromInsideTheLethalZone) {
  // The robot ended up 5 cm from a wall (say after a bump): paths lead out of the lethal zone.
  std::vector<std::string> rows(20, "#" + std::string(28, '.') + "#");
  rows.front() = rows.back() = std::string(30, '#');
  const planner::Costmap map(test::ascii_grid(rows), planner::CostmapConfig{});
  ASSERT_FALSE(map.traversable({1, 10}));
  const auto path = planner::astar(map, {1, 10}, {15, 10});
  ASSERT_TRUE(path.has_value());
  EXPECT_NEAR(path->points.back().x, 15.5 * 0.05, 1e-9);
  const auto field = planner::dijkstra(map, {1, 10});
  const auto walked = planner::path_to(map, field, {15, 10});
  ASSERT_TRUE(walked.has_value());
  EXPECT_NEAR(walked->cost, path->cost, 1e-4);
  EXPECT_NEAR(walked->points.front().x, 1.5 * 0.05, 1e-9) << "it starts inside the lethal zone";
}
