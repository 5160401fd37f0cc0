#include "vemx/planner/path_search.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

namespace vemx::planner {

namespace {

constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
constexpr float kStep[8] = {1, 1, 1, 1, float(M_SQRT2), float(M_SQRT2), float(M_SQRT2), float(M_SQRT2)};

struct Entry {
  float priority;
  std::uint32_t index;
  bool operator>(const Entry& o) const { return priority > o.priority || (priority == o.priority && index > o.index); }
};

/// Calls visit(neighbour_index, step_cost) for every cell a search may step to from cell i: 8-connected, no
/// corner cutting, a step costing its length times the mean of both cells' multipliers. A lethal-zone
/// cell the robot is escaping from (after a bump) counts as costly rather than forbidden.
template <typename Visit>
void for_each_step(const Costmap& map, std::size_t i, Visit&& visit) {
  const OccupancyGrid& grid = map.grid();
  const int w = grid.width, h = grid.height;
  const float* m = map.multipliers().data();
  const float res = float(grid.resolution_m);
  const float escape_multiplier = float(1.0 + 2.0 * map.config().inflation_weight);
  const int x = int(i % std::size_t(w)), y = int(i / std::size_t(w));
  const bool escaping = std::isinf(m[i]);
  const float here = escaping ? escape_multiplier : m[i];
  const bool interior = x > 0 && y > 0 && x < w - 1 && y < h - 1;
  const std::ptrdiff_t offset[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  auto passable = [&](int k) {
    const std::size_t n = std::size_t(std::ptrdiff_t(i) + offset[k]);
    return !std::isinf(m[n]) || (escaping && map.enterable({x, y}, {x + kDx[k], y + kDy[k]}));
  };
  bool open[4];
  for (int k = 0; k < 8; ++k) {
    if (!interior) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= w || ny >= h) {
        if (k < 4) open[k] = false;
        continue;
      }
    }
    // Diagonal steps (k >= 4) need both straight neighbours beside them open: no corner cutting.
    if (k < 4) {
      open[k] = passable(k);
      if (!open[k]) continue;
    } else {
      const bool side_x = kDx[k] > 0 ? open[0] : open[1], side_y = kDy[k] > 0 ? open[2] : open[3];
      if (!side_x || !side_y || !passable(k)) continue;
    }
    const std::size_t n = std::size_t(std::ptrdiff_t(i) + offset[k]);
    const float there = std::isinf(m[n]) ? escape_multiplier : m[n];
    visit(n, kStep[k] * res * 0.5f * (here + there));
  }
}

}  // namespace

DistanceField dijkstra(const Costmap& costmap, Cell start) {
  // Dial's bucket queue: buckets as wide as the cheapest step, so no cell can improve another of its own
  // bucket and every cell popped from the current bucket is final (exact Dijkstra, O(1) queue operations).
  const OccupancyGrid& grid = costmap.grid();
  DistanceField field{std::vector<float>(grid.cells.size(), DistanceField::kUnreached)};
  if (!grid.contains(start) || grid.at(start) == OccupancyGrid::occupied) return field;
  std::vector<float>& cost = field.cost;
  const double width = grid.resolution_m;  // the cheapest step: one cell straight at multiplier 1
  std::vector<std::vector<std::uint32_t>> buckets(1);
  std::vector<std::uint8_t> settled(grid.cells.size(), 0);
  auto bucket_of = [&](float c) { return std::size_t(double(c) / width); };
  cost[grid.index(start)] = 0;
  buckets[0].push_back(std::uint32_t(grid.index(start)));
  for (std::size_t b = 0; b < buckets.size(); ++b) {
    for (std::size_t k = 0; k < buckets[b].size(); ++k) {
      const std::uint32_t i = buckets[b][k];
      if (settled[i]) continue;  // queued again at a lower cost and already done
      settled[i] = 1;
      const float base = cost[i];
      for_each_step(costmap, i, [&](std::size_t n, float step) {
        const float candidate = base + step;
        if (candidate < cost[n]) {
          cost[n] = candidate;
          const std::size_t nb = bucket_of(candidate);
          if (nb >= buckets.size()) buckets.resize(nb + 1);
          buckets[nb].push_back(std::uint32_t(n));
        }
      });
    }
    std::vector<std::uint32_t>().swap(buckets[b]);
  }
  return field;
}

std::optional<Path> astar(const Costmap& costmap, Cell start, Cell goal) {
  const OccupancyGrid& grid = costmap.grid();
  if (!grid.contains(goal) || !costmap.traversable(goal) || !grid.contains(start) || grid.at(start) == OccupancyGrid::occupied)
    return std::nullopt;
  const float res = float(grid.resolution_m);
  // Octile distance times the cheapest multiplier (1): admissible, so the path is optimal.
  auto octile = [&](std::size_t i) {
    const Cell c = grid.cell_of(i);
    const float dx = float(std::abs(c.x - goal.x)), dy = float(std::abs(c.y - goal.y));
    return res * (std::max(dx, dy) + (float(M_SQRT2) - 1.0f) * std::min(dx, dy));
  };
  std::vector<float> cost(grid.cells.size(), DistanceField::kUnreached);
  std::vector<std::int32_t> parent(grid.cells.size(), -1);
  std::vector<Entry> heap;
  const std::size_t start_index = grid.index(start), goal_index = grid.index(goal);
  cost[start_index] = 0;
  heap.push_back({octile(start_index), std::uint32_t(start_index)});
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), std::greater<>());
    const Entry e = heap.back();
    heap.pop_back();
    const float base = cost[e.index];
    if (e.priority > base + octile(e.index)) continue;  // superseded by a cheaper entry
    if (e.index == goal_index) break;
    for_each_step(costmap, e.index, [&](std::size_t n, float step) {
      const float candidate = base + step;
      if (candidate < cost[n]) {
        cost[n] = candidate;
        parent[n] = std::int32_t(e.index);
        heap.push_back({candidate + octile(n), std::uint32_t(n)});
        std::push_heap(heap.begin(), heap.end(), std::greater<>());
      }
    });
  }
  if (cost[goal_index] == DistanceField::kUnreached) return std::nullopt;
  Path path;
  path.cost = cost[goal_index];
  for (std::int32_t i = std::int32_t(goal_index); i >= 0; i = parent[std::size_t(i)]) path.points.push_back(grid.center(grid.cell_of(std::size_t(i))));
  std::reverse(path.points.begin(), path.points.end());
  for (std::size_t i = 1; i < path.points.size(); ++i)
    path.length_m += std::hypot(path.points[i].x - path.points[i - 1].x, path.points[i].y - path.points[i - 1].y);
  return path;
}

}  // namespace vemx::planner
