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
  const std::ptrdiff_t w = grid.width;
  const float* m = map.multipliers().data();
  const float res = float(grid.resolution_m);
  const float escape_multiplier = float(1.0 + 2.0 * map.config().inflation_weight);
  const bool escaping = std::isinf(m[i]);
  const float here = escaping ? escape_multiplier : m[i];
  const std::ptrdiff_t offset[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  // The border ring is lethal and never enterable, so neighbours of a cell being expanded are in the grid.
  auto passable = [&](int k) {
    if (!std::isinf(m[std::ptrdiff_t(i) + offset[k]])) return true;
    if (!escaping) return false;
    const Cell c = grid.cell_of(i);
    return map.enterable(c, {c.x + kDx[k], c.y + kDy[k]});
  };
  bool open[4];
  for (int k = 0; k < 4; ++k) open[k] = passable(k);
  for (int k = 0; k < 8; ++k) {
    // Diagonal steps (k >= 4) need both straight neighbours beside them open: no corner cutting.
    if (k < 4 ? !open[k] : (!(kDx[k] > 0 ? open[0] : open[1]) || !(kDy[k] > 0 ? open[2] : open[3]) || !passable(k))) continue;
    const std::size_t n = std::size_t(std::ptrdiff_t(i) + offset[k]);
    const float there = std::isinf(m[n]) ? escape_multiplier : m[n];
    visit(n, kStep[k] * res * 0.5f * (here + there));
  }
}

Path trace(const OccupancyGrid& grid, const std::vector<std::int32_t>& parent, std::size_t goal, float cost) {
  Path path;
  path.cost = cost;
  for (std::int32_t i = std::int32_t(goal); i >= 0; i = parent[std::size_t(i)]) path.points.push_back(grid.center(grid.cell_of(std::size_t(i))));
  std::reverse(path.points.begin(), path.points.end());
  for (std::size_t i = 1; i < path.points.size(); ++i)
    path.length_m += std::hypot(path.points[i].x - path.points[i - 1].x, path.points[i].y - path.points[i - 1].y);
  return path;
}

/// A search may start anywhere inside the border that is not an obstacle (possibly in the lethal zone).
bool can_start(const OccupancyGrid& grid, Cell c) {
  return c.x > 0 && c.y > 0 && c.x < grid.width - 1 && c.y < grid.height - 1 && grid.at(c) != OccupancyGrid::occupied;
}

}  // namespace

DistanceField dijkstra(const Costmap& costmap, Cell start) {
  // Dial's bucket queue: buckets as wide as the cheapest step (one cell at multiplier 1), so no cell can
  // improve another of its own bucket and every cell taken from the current bucket is final: exact
  // Dijkstra with O(1) queue operations. Steps span at most a few buckets, so a small ring of reused
  // buckets holds every queued cell.
  const OccupancyGrid& grid = costmap.grid();
  DistanceField field{std::vector<float>(grid.cells.size(), DistanceField::kUnreached), grid.index(start)};
  if (!can_start(grid, start)) return field;
  std::vector<float>& cost = field.cost;
  const double inverse_width = 1.0 / grid.resolution_m;                         // buckets one cheapest step wide
  const double max_multiplier = 1.0 + 2.0 * costmap.config().inflation_weight;  // the escape multiplier is the largest
  std::size_t ring = 1;                                                         // a power of two, so that the slot is a mask, not a division
  while (double(ring) < M_SQRT2 * max_multiplier + 2.0) ring *= 2;
  const std::size_t mask = ring - 1;
  std::vector<std::vector<std::uint32_t>> buckets(ring);
  const float inverse = float(inverse_width);
  auto bucket_of = [&](float c) { return std::size_t(c * inverse); };
  cost[grid.index(start)] = 0;
  buckets[0].push_back(std::uint32_t(grid.index(start)));
  std::size_t queued = 1;
  const float* m = costmap.multipliers().data();
  float* c = cost.data();
  const std::ptrdiff_t w = grid.width;
  const std::ptrdiff_t offset[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  const float res = float(grid.resolution_m), diagonal = float(M_SQRT2) * res;
  auto relax = [&](std::uint32_t i, std::size_t n, float step) {
    const float candidate = c[i] + step;
    if (candidate < c[n]) {
      c[n] = candidate;
      buckets[bucket_of(candidate) & mask].push_back(std::uint32_t(n));
      ++queued;
    }
  };
  for (std::size_t b = 0; queued > 0; ++b) {
    std::vector<std::uint32_t>& bucket = buckets[b & mask];
    for (std::size_t k = 0; k < bucket.size(); ++k) {
      const std::uint32_t i = bucket[k];
      --queued;
      if (bucket_of(c[i]) != b) continue;  // queued again later at a lower cost, and done then
      const float here = m[i];
      if (std::isinf(here)) {  // escaping from the lethal zone: the general rule
        for_each_step(costmap, i, [&](std::size_t n, float step) { relax(i, n, step); });
        continue;
      }
      // The common case, unrolled: straight steps, then diagonals whose two sides are open.
      bool open[4];
      for (int d = 0; d < 4; ++d) {
        const std::size_t n = std::size_t(std::ptrdiff_t(i) + offset[d]);
        open[d] = !std::isinf(m[n]);
        if (open[d]) relax(i, n, res * 0.5f * (here + m[n]));
      }
      for (int d = 4; d < 8; ++d) {
        if (!(kDx[d] > 0 ? open[0] : open[1]) || !(kDy[d] > 0 ? open[2] : open[3])) continue;
        const std::size_t n = std::size_t(std::ptrdiff_t(i) + offset[d]);
        if (!std::isinf(m[n])) relax(i, n, diagonal * 0.5f * (here + m[n]));
      }
    }
    bucket.clear();
  }
  return field;
}

std::optional<Path> astar(const Costmap& costmap, Cell start, Cell goal) {
  const OccupancyGrid& grid = costmap.grid();
  if (!costmap.traversable(goal) || !can_start(grid, start)) return std::nullopt;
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
  return trace(grid, parent, goal_index, cost[goal_index]);
}

std::optional<Path> path_to(const Costmap& costmap, const DistanceField& field, Cell goal) {
  const OccupancyGrid& grid = costmap.grid();
  if (!field.reached(grid, goal)) return std::nullopt;
  // Walk back from the goal through predecessors on a shortest path: neighbours n from which Dijkstra could
  // step here, with cost[n] + step least (equal to cost[here], the field being exact). Their costs fall
  // strictly, so the walk ends at the start.
  const std::size_t goal_index = grid.index(goal);
  const std::ptrdiff_t w = grid.width;
  const std::ptrdiff_t offset[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  std::vector<std::size_t> cells{goal_index};
  for (std::size_t here = goal_index; here != field.start;) {
    std::size_t best = here;
    float best_cost = DistanceField::kUnreached;
    for (const std::ptrdiff_t o : offset) {
      const std::ptrdiff_t candidate = std::ptrdiff_t(here) - o;
      if (candidate < 0 || std::size_t(candidate) >= grid.cells.size()) continue;
      const std::size_t n = std::size_t(candidate);
      if (!(field.cost[n] < field.cost[here])) continue;
      for_each_step(costmap, n, [&](std::size_t to, float step) {
        if (to == here && field.cost[n] + step < best_cost) {
          best_cost = field.cost[n] + step;
          best = n;
        }
      });
    }
    if (best == here || cells.size() > grid.cells.size()) return std::nullopt;  // cannot happen on a Dijkstra field
    cells.push_back(best);
    here = best;
  }
  Path path;
  path.cost = field.cost[goal_index];
  for (auto it = cells.rbegin(); it != cells.rend(); ++it) path.points.push_back(grid.center(grid.cell_of(*it)));
  for (std::size_t i = 1; i < path.points.size(); ++i)
    path.length_m += std::hypot(path.points[i].x - path.points[i - 1].x, path.points[i].y - path.points[i - 1].y);
  return path;
}

}  // namespace vemx::planner
