#pragma once
// Traversal costs on an occupancy grid: cells closer to an obstacle than the robot's radius plus a margin
// are lethal, and a cost that decays with clearance keeps paths off walls. Unknown space is not planned
// through: every goal is a known free cell.

#include <cstdint>
#include <limits>
#include <optional>
#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/grid.hpp"

namespace vemx::planner {

struct CostmapConfig {
  /// The robot's footprint radius (TurtleBot3 Burger). Not a setting: ExplorationController sets it from the
  /// robot's own robot::MotionLimits::radius_m, which the follower and recovery use too; widen the lethal
  /// zone with safety_margin_m.
  double robot_radius_m = 0.105;
  double safety_margin_m = 0.05;     ///< added to the radius: the lethal zone
  double inflation_radius_m = 0.5;   ///< clearance beyond which a cell costs nothing extra
  double cost_scaling_factor = 6.0;  ///< exponential decay of the extra cost per metre of clearance (Nav2's name)
  double inflation_weight = 3.0;     ///< extra cost at the edge of the lethal zone, relative to free travel

  /// The settable fields (DESIGN.md §5), robot_radius_m excepted (above). Cross-field rule in
  /// validate(ExplorationConfig): inflation_radius_m at least robot_radius_m.
  static constexpr auto fields() {
    using S = CostmapConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("safety_margin_m", &S::safety_margin_m, "m", closed(0, 5), "added to the robot's radius: the lethal zone"),
        // Bounded: the inflation visits every cell within the radius of each obstacle (800 m took 1 GiB).
        number("inflation_radius_m", &S::inflation_radius_m, "m", open_closed(0, 10), "clearance beyond which a cell costs nothing extra"),
        number("cost_scaling_factor", &S::cost_scaling_factor, "1/m", non_negative().finite_only(), "decay of the extra cost per metre of clearance"),
        number("inflation_weight", &S::inflation_weight, "", non_negative().finite_only(),
               "extra cost at the lethal zone's edge, relative to free travel"),
    };
  }
};

class Costmap {
 public:
  Costmap(OccupancyGrid grid, const CostmapConfig& config);

  const OccupancyGrid& grid() const { return grid_; }
  const CostmapConfig& config() const { return config_; }
  /// Free, known and outside the lethal zone.
  bool traversable(Cell c) const { return grid_.contains(c) && multiplier_[grid_.index(c)] < kLethal; }
  /// Cost of travelling one metre through the cell: 1 in the open, more near walls, infinite when lethal.
  float multiplier(Cell c) const { return multiplier_[grid_.index(c)]; }
  /// Distance from the cell's centre to the nearest occupied cell's centre, in metres.
  float clearance_m(Cell c) const { return clearance_[grid_.index(c)]; }
  const std::vector<float>& multipliers() const { return multiplier_; }
  /// Whether a search may step from `from` into `to`: into traversable cells, or, to escape after the robot
  /// ended up inside the lethal zone, into known free cells with no less clearance.
  bool enterable(Cell from, Cell to) const {
    if (to.x <= 0 || to.y <= 0 || to.x >= grid_.width - 1 || to.y >= grid_.height - 1) return false;
    const std::size_t t = grid_.index(to);
    if (multiplier_[t] < kLethal) return true;
    const std::size_t f = grid_.index(from);
    return multiplier_[f] == kLethal && grid_.cells[t] == OccupancyGrid::free && clearance_[t] >= clearance_[f];
  }

  static constexpr float kLethal = std::numeric_limits<float>::infinity();

 private:
  OccupancyGrid grid_;
  CostmapConfig config_;
  std::vector<float> clearance_;
  std::vector<float> multiplier_;
};

/// Exact Euclidean distance (in cells) from each cell to the nearest cell for which `is_site` holds.
std::vector<float> distance_transform(int width, int height, const std::vector<std::uint8_t>& is_site);

}  // namespace vemx::planner
