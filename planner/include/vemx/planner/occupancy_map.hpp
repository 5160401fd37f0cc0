#pragma once
// The robot's map: an OctoMap built from laser scans, projected to a 2D occupancy grid over the robot's
// height band when the planner asks for one.

#include <memory>
#include <tuple>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/grid.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::planner {

struct MapConfig {
  double resolution_m = 0.05;    ///< OctoMap voxel edge
  double laser_height_m = 0.17;  ///< height of the scan plane above the floor (TurtleBot3 LDS-01)
  double band_min_m = 0.05;      ///< the robot's height band: what lies in it blocks the robot
  double band_max_m = 0.35;
  double prob_hit = 0.7;  ///< OctoMap's defaults
  double prob_miss = 0.4;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;
  double padding_m = 1.0;  ///< projected grids extend this far beyond what is mapped

  /// The settable fields (DESIGN.md §5); padding_m is not one: it sizes the grid, not what is mapped.
  /// Cross-field rules are in validate(ExplorationConfig): band_min_m < band_max_m, clamp_min < clamp_max.
  static constexpr auto fields() {
    using S = MapConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("resolution_m", &S::resolution_m, "m", closed(0.01, 1.0), "OctoMap voxel edge"),
        number("laser_height_m", &S::laser_height_m, "m", any().finite_only(), "height of the scan plane above the floor"),
        number("band_min_m", &S::band_min_m, "m", any().finite_only(), "bottom of the robot's height band"),
        number("band_max_m", &S::band_max_m, "m", any().finite_only(), "top of the robot's height band"),
        number("prob_hit", &S::prob_hit, "", open(0.5, 1.0), "occupancy probability of a hit (OctoMap)"),
        number("prob_miss", &S::prob_miss, "", open(0.0, 0.5), "occupancy probability of a miss (OctoMap)"),
        number("clamp_min", &S::clamp_min, "", open(0.0, 1.0), "lower clamping threshold (OctoMap)"),
        number("clamp_max", &S::clamp_max, "", open(0.0, 1.0), "upper clamping threshold (OctoMap)"),
    };
  }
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
