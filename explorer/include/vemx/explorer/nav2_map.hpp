#pragma once
// An occupancy grid as Nav2's map_saver writes it in trinary mode: a binary PGM (P5), one byte per cell with
// occupied 0 (black), free 254 (white) and unknown 205 (grey), the top row (greatest y) first, and beside it
// the YAML that nav2_map_server (and ROS 1's map_server) loads it from: image, mode, resolution, origin
// [x, y, yaw] of the lower-left cell's corner, negate, occupied_thresh, free_thresh.

#include <filesystem>
#include <string>

#include "vemx/planner/grid.hpp"

namespace vemx::explorer {

constexpr unsigned char kPgmOccupied = 0;
constexpr unsigned char kPgmFree = 254;
constexpr unsigned char kPgmUnknown = 205;
/// map_saver's occupied threshold.
constexpr double kNav2OccupiedThresh = 0.65;
/// ROS 1 map_saver's free threshold, not Nav2 map_saver's 0.25: the loader takes a pixel's occupancy as
/// (255 - value) / 255 and a cell as free below free_thresh, so under 0.25 the unknown grey 205 (50 / 255 =
/// 0.19608) would load as free; under 0.196 it loads as unknown, and free 254 and occupied 0 as themselves.
constexpr double kNav2FreeThresh = 0.196;

/// The PGM's bytes: "P5", a comment, "WIDTH HEIGHT", "255", then the cells. A cell's byte follows map_saver:
/// unknown (outside [0, 100]) 205, at most 20 (free_thresh, rounded to a percent) 254, at least 65 (occupied_thresh)
/// 0, else 205.
std::string nav2_pgm(const planner::OccupancyGrid& grid);
/// The YAML naming `image` (a path relative to the YAML's folder, as map_saver writes it). Numbers are
/// written in full (shortest round trip), so that the origin read back is the grid's origin exactly.
std::string nav2_yaml(const planner::OccupancyGrid& grid, const std::string& image);
/// Writes the PGM to `pgm` and its YAML beside it (the same name ending in .yaml), each to a temporary name
/// first and then renamed.
void write_nav2_map(const planner::OccupancyGrid& grid, const std::filesystem::path& pgm);

}  // namespace vemx::explorer
