#pragma once
// The emulator's SLAM map for `vemx-sim ros2 --slam`: each scan inserted at the robot's true pose into
// vemx's own occupancy map (OctoMap, 5 cm), as a SLAM node that has closed its loops would map the building.

#include "vemx/planner/occupancy_map.hpp"
#include "vemx/ros2_backend/emulator.hpp"

namespace vemx::sim::tools {

class ScanMapper final : public ros2::MapBuilder {
 public:
  void insert(const robot::LaserScan& scan, const robot::Pose2& true_pose) override { map_.insert(scan, true_pose); }
  robot::MapGrid map() const override {
    const planner::OccupancyGrid& g = map_.grid();
    return {0.0, g.resolution_m, g.origin, g.width, g.height, g.cells};
  }

 private:
  planner::OccupancyMap map_;
};

}  // namespace vemx::sim::tools
