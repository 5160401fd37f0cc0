#pragma once
// Frontier search with explore_lite's semantics and without its faults: a frontier cell is unknown with
// a free 4-neighbour; frontier cells group 8-connected; groups shorter than min_frontier_size are dropped.
// Unlike explore_lite the centroid is the true mean of the cells, distance is measured along the grid
// from the robot (so unreachable frontiers are never chosen), the orientation term is applied, and
// blacklist entries expire.

#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/costmap.hpp"
#include "vemx/planner/path_search.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::planner {

/// explore_lite's parameter names and the values of its launch file.
struct FrontierConfig {
  double potential_scale = 3.0;    ///< weight of the distance to the frontier
  double orientation_scale = 0.0;  ///< weight of the turn towards the frontier, radians
  double gain_scale = 1.0;         ///< weight of the frontier's size
  double min_frontier_size = 0.5;  ///< metres

  /// The settable fields (DESIGN.md §5).
  static constexpr auto fields() {
    using S = FrontierConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("potential_scale", &S::potential_scale, "1/m", non_negative().finite_only(), "weight of the distance to the frontier"),
        number("orientation_scale", &S::orientation_scale, "1/rad", non_negative().finite_only(), "weight of the turn towards the frontier"),
        number("gain_scale", &S::gain_scale, "1/m", non_negative().finite_only(), "weight of the frontier's size"),
        number("min_frontier_size", &S::min_frontier_size, "m", non_negative(), "smaller frontiers are dropped"),
    };
  }
};

struct Frontier {
  std::vector<Cell> cells;
  Point2 centroid;          ///< mean of the cells' centres
  double size_m = 0.0;      ///< number of cells times the resolution
  double distance_m = 0.0;  ///< path cost along the grid from the robot to the frontier
  Point2 goal;              ///< the reachable free cell beside the frontier nearest its centroid
  Cell goal_cell;
  double heading_change_rad = 0.0;  ///< turn from the robot's heading to face the goal
  double curiosity_bonus = 0.0;     ///< subtracted from the cost; zero without a curiosity source
  double cost = 0.0;
};

/// A bonus that lowers a frontier's cost (the curiosity field); `grid` is the grid the frontier's cells index.
class FrontierBonus {
 public:
  virtual ~FrontierBonus() = default;
  virtual double bonus(const Frontier& frontier, const OccupancyGrid& grid, const robot::Pose2& robot_pose) const = 0;
};

/// cost = potential_scale * distance * resolution - gain_scale * size + orientation_scale * turn - bonus.
/// The distance term carries the grid resolution as explore_lite's does, so its parameter values mean the same.
double frontier_cost(const Frontier& frontier, double resolution_m, const FrontierConfig& config);

/// Every reachable frontier of at least min_frontier_size, cheapest first.
std::vector<Frontier> find_frontiers(const Costmap& costmap, const DistanceField& from_robot, const robot::Pose2& robot_pose,
                                     const FrontierConfig& config, const FrontierBonus* bonus = nullptr);

/// Goals that failed, with a radius, for a while.
class GoalBlacklist {
 public:
  GoalBlacklist(double radius_m, double duration_s) : radius_m_(radius_m), duration_s_(duration_s) {}
  void add(Point2 goal, double now_s);
  bool contains(Point2 p, double now_s) const;
  /// Drops expired entries; returns how many remain.
  std::size_t expire(double now_s);
  std::size_t size() const { return entries_.size(); }
  void clear() { entries_.clear(); }

 private:
  struct Entry {
    Point2 goal;
    double expires_s;
  };
  double radius_m_, duration_s_;
  std::vector<Entry> entries_;
};

}  // namespace vemx::planner
