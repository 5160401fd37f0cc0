#pragma once
// The robot's map: an OctoMap built from laser scans, projected to a 2D occupancy grid over the robot's
// height band when the planner asks for one.

#include <memory>

#include "vemx/planner/grid.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::planner {

struct MapConfig {
  double resolution_m = 0.05;     ///< OctoMap voxel edge
  double laser_height_m = 0.17;   ///< height of the scan plane above the floor (TurtleBot3 LDS-01)
  double band_min_m = 0.05;       ///< the robot's height band: what lies in it blocks the robot
  double band_max_m = 0.35;
  double prob_hit = 0.7;          ///< OctoMap's defaults
  double prob_miss = 0.4;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;
  double padding_m = 1.0;         ///< projected grids extend this far beyond what is mapped
};

class OccupancyMap {
 public:
  explicit OccupancyMap(MapConfig config = {});
  ~OccupancyMap();
  OccupancyMap(OccupancyMap&&) noexcept;
  OccupancyMap& operator=(OccupancyMap&&) noexcept;

  /// Inserts one scan taken at `pose`: every beam clears free space up to where it ends and a return marks
  /// the cell it hit occupied; a beam without a return (+inf) clears up to the maximum range and marks
  /// nothing; -inf, NaN and beams shorter than range_min are skipped.
  void insert(const robot::LaserScan& scan, const robot::Pose2& pose);
  /// The 2D grid (kept up to date by every insert): a column is occupied if any voxel of the height band is,
  /// free if any is known free.
  OccupancyGrid project() const;
  /// The same grid without a copy; valid until the next insert.
  const OccupancyGrid& grid() const;
  const MapConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::planner
