#pragma once
// Occupancy grids drawn as text for tests: '#' occupied, '.' free, '?' unknown; the first line is the top row.

#include <string>
#include <vector>

#include "vemx/planner/grid.hpp"

namespace vemx::test {

inline planner::OccupancyGrid ascii_grid(const std::vector<std::string>& rows, double resolution_m = 0.05) {
  const int h = int(rows.size()), w = int(rows.front().size());
  planner::OccupancyGrid grid(resolution_m, {0.0, 0.0}, w, h);
  for (int r = 0; r < h; ++r) {
    for (int x = 0; x < w; ++x) {
      const char c = rows[std::size_t(r)][std::size_t(x)];
      grid.at({x, h - 1 - r}) = c == '#'   ? planner::OccupancyGrid::occupied
                                : c == '.' ? planner::OccupancyGrid::free
                                           : planner::OccupancyGrid::unknown;
    }
  }
  return grid;
}

/// A grid of `w` x `h` cells, free inside a one-cell wall, unknown nowhere.
inline planner::OccupancyGrid walled_room(int w, int h, double resolution_m = 0.05) {
  std::vector<std::string> rows;
  for (int r = 0; r < h; ++r) {
    std::string row(std::size_t(w), r == 0 || r == h - 1 ? '#' : '.');
    row.front() = row.back() = '#';
    rows.push_back(row);
  }
  return ascii_grid(rows, resolution_m);
}

}  // namespace vemx::test
