#include "vemx/planner/occupancy_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace vemx;
using planner::OccupancyGrid;

namespace {

/// A scan from the centre of a square room whose walls stand `half_m` away on every side. The tests keep
/// walls and probes off voxel boundaries (multiples of 5 cm), where rounding may put a point either side.
robot::LaserScan square_room_scan(double half_m, double range_max = 3.5) {
  robot::LaserScan scan;
  scan.angle_increment_rad = 2 * std::numbers::pi / 360;
  scan.range_max_m = range_max;
  for (int i = 0; i < 360; ++i) {
    const double a = scan.angle_of(std::size_t(i));
    const double r = half_m / std::max(std::abs(std::cos(a)), std::abs(std::sin(a)));
    scan.ranges_m.push_back(r <= range_max ? float(r) : robot::LaserScan::no_return);
  }
  return scan;
}

}  // namespace

TEST(OccupancyMap, ProjectsWallsAsOccupiedAndTheInsideAsFree) {
  planner::OccupancyMap map;
  map.insert(square_room_scan(1.02), {0, 0, 0});
  const OccupancyGrid grid = map.project();
  EXPECT_DOUBLE_EQ(grid.resolution_m, 0.05);
  EXPECT_EQ(grid.at(grid.cell_at({1.025, 0.025})), OccupancyGrid::occupied);
  EXPECT_EQ(grid.at(grid.cell_at({0.025, -1.025})), OccupancyGrid::occupied);
  EXPECT_EQ(grid.at(grid.cell_at({0.975, 0.025})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({0.525, 0.525})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({0.025, 0.025})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({1.325, 0.025})), OccupancyGrid::unknown) << "behind the wall nothing is known";
  // Free area: the 2 x 2 m inside, less what the beams between degrees miss near the corners.
  EXPECT_NEAR(grid.free_area_m2(), 4.0, 0.5);
}

TEST(OccupancyMap, BeamsWithoutAReturnClearToTheMaximumRangeAndMarkNothing) {
  planner::OccupancyMap map;
  robot::LaserScan scan = square_room_scan(1.0);
  for (float& r : scan.ranges_m) r = robot::LaserScan::no_return;
  map.insert(scan, {0, 0, 0});
  const OccupancyGrid grid = map.project();
  EXPECT_EQ(std::count(grid.cells.begin(), grid.cells.end(), OccupancyGrid::occupied), 0);
  // Along the beams at 0 and 90 degrees (which run just inside the cells at y, x in [0, 0.05)).
  EXPECT_EQ(grid.at(grid.cell_at({3.325, 0.025})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({0.025, 3.325})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({3.825, 0.025})), OccupancyGrid::unknown) << "beyond the maximum range";
}

TEST(OccupancyMap, TooCloseAndInvalidBeamsAreSkipped) {
  planner::OccupancyMap map;
  robot::LaserScan scan = square_room_scan(1.02);
  scan.ranges_m.assign(360, std::numeric_limits<float>::quiet_NaN());
  scan.ranges_m[0] = -std::numeric_limits<float>::infinity();  // REP 117: too close to measure
  scan.ranges_m[90] = 1.02f;
  scan.ranges_m[180] = 0.05f;  // below range_min: invalid
  map.insert(scan, {0, 0, 0});
  const OccupancyGrid grid = map.project();
  EXPECT_EQ(grid.at(grid.cell_at({0.025, 1.025})), OccupancyGrid::occupied);
  EXPECT_EQ(grid.at(grid.cell_at({0.025, 0.525})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({0.075, 0.025})), OccupancyGrid::unknown) << "the -inf beam cleared nothing";
  EXPECT_EQ(grid.at(grid.cell_at({-0.025, 0.025})), OccupancyGrid::unknown) << "the short beam marked nothing";
  EXPECT_EQ(std::count(grid.cells.begin(), grid.cells.end(), OccupancyGrid::occupied), 1);
}

TEST(OccupancyMap, AMovedObstacleIsClearedByLaterScans) {
  planner::OccupancyMap map;
  map.insert(square_room_scan(0.52), {0, 0, 0});
  ASSERT_EQ(map.project().at(map.project().cell_at({0.525, 0.025})), OccupancyGrid::occupied);
  const robot::LaserScan far = square_room_scan(1.52);
  map.insert(far, {0, 0, 0});
  EXPECT_EQ(map.project().at(map.project().cell_at({0.525, 0.025})), OccupancyGrid::occupied) << "one miss is not enough";
  for (int i = 0; i < 3; ++i) map.insert(far, {0, 0, 0});
  const OccupancyGrid grid = map.project();
  EXPECT_EQ(grid.at(grid.cell_at({0.525, 0.025})), OccupancyGrid::free);
  EXPECT_EQ(grid.at(grid.cell_at({1.525, 0.025})), OccupancyGrid::occupied);
}

TEST(OccupancyMap, GridGrowsAsTheRobotMovesAndKeepsWhatItKnew) {
  planner::OccupancyMap map;
  map.insert(square_room_scan(1.02), {0, 0, 0});
  map.insert(square_room_scan(1.02), {10, 10, 0});
  const OccupancyGrid grid = map.project();
  EXPECT_EQ(grid.at(grid.cell_at({1.025, 0.025})), OccupancyGrid::occupied);
  EXPECT_EQ(grid.at(grid.cell_at({11.025, 10.025})), OccupancyGrid::occupied);
  EXPECT_EQ(grid.at(grid.cell_at({5.025, 5.025})), OccupancyGrid::unknown);
}

TEST(OccupancyMap, VoxelsAtAClampingThresholdStillChangeAtTheScanOctoMapsLogOddsGive) {
  // Log-odds with the defaults: a hit +0.847 (0.7), a miss -0.405 (0.4), clamped to [-2.0, 3.511]
  // (0.1192, 0.971); occupied from 0.
  planner::OccupancyMap map;
  const robot::LaserScan near = square_room_scan(0.52), far = square_room_scan(1.52);
  const robot::Point2 probe{0.525, 0.025};
  auto state = [&] { return map.project().at(map.project().cell_at(probe)); };
  for (int i = 0; i < 20; ++i) map.insert(far, {0, 0, 0});  // long seen free: clamped at -2.0
  map.insert(near, {0, 0, 0});
  map.insert(near, {0, 0, 0});
  EXPECT_EQ(state(), OccupancyGrid::free) << "-2.0 + 2 hits = -0.31";
  map.insert(near, {0, 0, 0});
  EXPECT_EQ(state(), OccupancyGrid::occupied) << "+ a third hit = 0.54";
  for (int i = 0; i < 17; ++i) map.insert(near, {0, 0, 0});  // long seen occupied: clamped at 3.511
  for (int i = 0; i < 8; ++i) map.insert(far, {0, 0, 0});
  EXPECT_EQ(state(), OccupancyGrid::occupied) << "3.511 - 8 misses = 0.27";
  map.insert(far, {0, 0, 0});
  EXPECT_EQ(state(), OccupancyGrid::free) << "- a ninth miss = -0.14";
}

TEST(OccupancyGrid, FreeAndKnownAreasCountTheirCells) {
  OccupancyGrid grid(0.1, {0.0, 0.0}, 10, 10);  // 100 cells of 0.01 m2, unknown
  EXPECT_EQ(grid.known_area_m2(), 0.0);
  for (int x = 0; x < 10; ++x) grid.at({x, 0}) = OccupancyGrid::occupied;  // 10 cells
  for (int x = 0; x < 5; ++x) grid.at({x, 1}) = OccupancyGrid::free;       // 5 cells
  EXPECT_NEAR(grid.free_area_m2(), 0.05, 1e-12);
  EXPECT_NEAR(grid.known_area_m2(), 0.15, 1e-12) << "free and occupied, not unknown";
}
