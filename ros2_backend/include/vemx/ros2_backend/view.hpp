#pragma once
// vemx's view of a trial for RViz2 and Foxglove, in plain values: the map as nav_msgs/OccupancyGrid, the path
// travelled, the frontiers coloured by their curiosity bonus, the goal and the SSIM. Published on the robot's
// participant, in the frame the robot's pose is in (map with SLAM, else odom).

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "vemx/robot/types.hpp"

namespace vemx::ros2 {

/// An occupancy grid as nav_msgs/OccupancyGrid holds it: row-major from the origin cell, -1 unknown,
/// 0 free, 100 occupied.
struct GridView {
  double resolution_m = 0.05;
  int width = 0;
  int height = 0;
  double origin_x_m = 0.0;  ///< the corner of cell (0, 0)
  double origin_y_m = 0.0;
  std::span<const std::int8_t> cells;  ///< the grid's own cells, not a copy: valid during the call
};

/// A frontier as vemx ranks it.
struct FrontierView {
  double x_m = 0.0;  ///< its centroid
  double y_m = 0.0;
  double cost = 0.0;   ///< lower is chosen first
  double bonus = 0.0;  ///< the curiosity bonus in its cost, >= 0
};

class ViewPublisher {
 public:
  virtual ~ViewPublisher() = default;
  virtual void publish_map(const GridView& grid) = 0;
  virtual void publish_path(const std::vector<robot::Pose2>& path) = 0;
  /// A sphere per frontier (red: a curiosity bonus, the strongest most saturated; grey: none), replacing
  /// the previous set.
  virtual void publish_frontiers(const std::vector<FrontierView>& frontiers) = 0;
  virtual void publish_goal(const robot::Pose2& goal) = 0;
  virtual void publish_ssim(double ssim) = 0;
};

}  // namespace vemx::ros2
