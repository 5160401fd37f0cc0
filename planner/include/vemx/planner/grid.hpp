#pragma once
// A 2D occupancy grid in the ROS convention (nav_msgs/OccupancyGrid): row-major from the lower-left
// corner, -1 unknown, 0 free, 100 occupied.

#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "vemx/robot/types.hpp"

namespace vemx::planner {

using robot::Point2;

struct Cell {
  int x = 0;
  int y = 0;
  friend bool operator==(Cell a, Cell b) { return a.x == b.x && a.y == b.y; }
};

struct OccupancyGrid {
  static constexpr std::int8_t unknown = -1;
  static constexpr std::int8_t free = 0;
  static constexpr std::int8_t occupied = 100;

  double resolution_m = 0.05;
  Point2 origin;  ///< world position of cell (0, 0)'s lower-left corner
  int width = 0;
  int height = 0;
  std::vector<std::int8_t> cells;

  OccupancyGrid() = default;
  OccupancyGrid(double resolution, Point2 origin_m, int w, int h, std::int8_t fill = unknown)
      : resolution_m(resolution), origin(origin_m), width(w), height(h), cells(std::size_t(w) * std::size_t(h), fill) {}

  bool contains(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < width && c.y < height; }
  std::size_t index(Cell c) const { return std::size_t(c.y) * std::size_t(width) + std::size_t(c.x); }
  Cell cell_of(std::size_t i) const { return {int(i % std::size_t(width)), int(i / std::size_t(width))}; }
  std::int8_t at(Cell c) const { return cells[index(c)]; }
  std::int8_t& at(Cell c) { return cells[index(c)]; }
  /// The cell holding a world point (which may lie outside the grid).
  Cell cell_at(Point2 p) const { return {int(std::floor((p.x - origin.x) / resolution_m)), int(std::floor((p.y - origin.y) / resolution_m))}; }
  Point2 center(Cell c) const { return {origin.x + (c.x + 0.5) * resolution_m, origin.y + (c.y + 0.5) * resolution_m}; }
  double cell_area_m2() const { return resolution_m * resolution_m; }
  /// Known free area in square metres.
  double free_area_m2() const;
  /// Known (free or occupied) area in square metres.
  double known_area_m2() const;
};

}  // namespace vemx::planner
