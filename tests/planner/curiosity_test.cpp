// Curiosity attribution on a hand-made grid: a low SSIM seen through the camera's view lowers exactly the
// frontiers inside it, in both modes.
#include "vemx/planner/curiosity.hpp"

#include <gtest/gtest.h>

using namespace vemx;
using planner::Cell;
using planner::OccupancyGrid;

namespace {

/// 10 x 10 m of free space centred on the origin, 5 cm cells.
OccupancyGrid open_grid() { return OccupancyGrid(0.05, {-5.0, -5.0}, 200, 200, OccupancyGrid::free); }

/// A frontier of a few cells around a world point.
planner::Frontier frontier_at(const OccupancyGrid& grid, double x, double y) {
  planner::Frontier f;
  for (int i = -3; i <= 3; ++i) f.cells.push_back(grid.cell_at({x, y + i * 0.05}));
  f.centroid = {x, y};
  f.size_m = 0.35;
  return f;
}

planner::CuriosityField field(planner::CuriosityMode mode = planner::CuriosityMode::paper) {
  planner::CuriosityConfig c;
  c.mode = mode;
  c.ssim_threshold = 0.85;
  c.paper_gain = 100.0;
  c.reference_gain = 10.0;
  c.view_range_m = 4.0;
  // The paper's restrictions, which these tests are about: frontiers in front of the robot and within the
  // view's range, a place standing for its most novel view of the last two minutes.
  c.front_half_angle_rad = M_PI / 2;
  c.reach_m = 4.0;
  c.place_statistic = planner::PlaceStatistic::lowest;
  c.sample_lifetime_s = 120.0;
  return planner::CuriosityField(c);
}

}  // namespace

TEST(Curiosity, ALowSsimLowersExactlyTheFrontiersInTheView) {
  const OccupancyGrid grid = open_grid();
  auto curiosity = field();
  const robot::Pose2 robot{0.0, 0.0, 0.0};
  curiosity.record(0.55, robot, grid, 10.0);
  const auto ahead = frontier_at(grid, 3.0, 0.0);  // in the view, 3 m ahead
  const auto edge = frontier_at(grid, 3.0, 1.4);   // about 25 degrees off the axis: still inside the 62-degree view
  const auto aside = frontier_at(grid, 0.0, 3.0);  // 90 degrees to the left: outside the view
  const auto far = frontier_at(grid, 4.8, 0.0);    // beyond the view's range
  EXPECT_NEAR(*curiosity.frontier_ssim(ahead, grid), 0.55, 1e-12);
  EXPECT_NEAR(curiosity.bonus(ahead, grid, robot), 100.0 * (0.85 - 0.55), 1e-9);
  EXPECT_NEAR(curiosity.bonus(edge, grid, robot), 30.0, 1e-9);
  EXPECT_FALSE(curiosity.frontier_ssim(aside, grid).has_value());
  EXPECT_EQ(curiosity.bonus(aside, grid, robot), 0.0);
  EXPECT_EQ(curiosity.bonus(far, grid, robot), 0.0);
  // Only frontiers in front of the robot: turned around, it gets no bonus for what it saw before.
  EXPECT_EQ(curiosity.bonus(ahead, grid, {0.0, 0.0, M_PI}), 0.0);
  // The place keeps its most novel view: a later familiar one does not take the bonus away...
  curiosity.record(0.90, robot, grid, 11.0);
  EXPECT_NEAR(curiosity.bonus(ahead, grid, robot), 30.0, 1e-9);
  // ...unless the field keeps the newest view instead.
  planner::CuriosityConfig newest = curiosity.config();
  newest.place_statistic = planner::PlaceStatistic::newest;
  planner::CuriosityField latest(newest);
  latest.record(0.55, robot, grid, 10.0);
  latest.record(0.90, robot, grid, 11.0);
  EXPECT_EQ(latest.bonus(ahead, grid, robot), 0.0);
}

TEST(Curiosity, TheMeanStatisticJudgesAPlaceByItsUsualViewsEachClipCountingOnce) {
  const OccupancyGrid grid = open_grid();
  planner::CuriosityConfig config = field().config();
  config.place_statistic = planner::PlaceStatistic::mean;
  planner::CuriosityField curiosity(config);
  const robot::Pose2 robot{0.0, 0.0, 0.0};
  const auto ahead = frontier_at(grid, 3.0, 0.0);
  // One noisy clip among familiar ones: the mean (0.55 + 0.97 * 3) / 4 = 0.865 is not below 0.85.
  curiosity.record(0.55, robot, grid, 1.0);
  for (double t : {2.0, 3.0, 4.0}) curiosity.record(0.97, robot, grid, t);
  EXPECT_NEAR(*curiosity.ssim_at({3.0, 0.0}), 0.865, 1e-12) << "24 rays cross the place; each clip counts once";
  EXPECT_NEAR(*curiosity.frontier_ssim(ahead, grid), 0.865, 1e-12);
  EXPECT_EQ(curiosity.bonus(ahead, grid, robot), 0.0);
  // A place seen mostly as novel keeps a bonus from the mean: (0.55 * 3 + 0.95) / 4 = 0.65.
  planner::CuriosityField novel(config);
  for (double t : {1.0, 2.0, 3.0}) novel.record(0.55, robot, grid, t);
  novel.record(0.95, robot, grid, 4.0);
  EXPECT_NEAR(novel.bonus(ahead, grid, robot), 100.0 * (0.85 - 0.65), 1e-9);
  // Views older than the lifetime are forgotten: a new view starts the place afresh.
  novel.record(0.80, robot, grid, 4.0 + config.sample_lifetime_s + 1.0);
  EXPECT_NEAR(*novel.ssim_at({3.0, 0.0}), 0.80, 1e-12);
  EXPECT_STREQ(planner::to_string(planner::place_statistic_from_string("mean")), "mean");
  EXPECT_THROW(planner::place_statistic_from_string("median"), std::invalid_argument);
}

TEST(Curiosity, WallsHideWhatLiesBehindThem) {
  OccupancyGrid grid = open_grid();
  for (double y = -2.0; y <= 2.0; y += 0.05) grid.at(grid.cell_at({2.0, y})) = OccupancyGrid::occupied;
  auto curiosity = field();
  const robot::Pose2 robot{0.0, 0.0, 0.0};
  curiosity.record(0.5, robot, grid, 0.0);
  EXPECT_TRUE(curiosity.ssim_at({1.5, 0.0}).has_value());
  EXPECT_FALSE(curiosity.ssim_at({3.0, 0.0}).has_value()) << "behind the wall";
  EXPECT_EQ(curiosity.bonus(frontier_at(grid, 3.0, 0.0), grid, robot), 0.0);
}

TEST(Curiosity, ReferenceModeIsThePaperCodesTenOverSsimAndSamplesExpire) {
  const OccupancyGrid grid = open_grid();
  auto curiosity = field(planner::CuriosityMode::reference);
  const robot::Pose2 robot{0.0, 0.0, 0.0};
  curiosity.record(0.5, robot, grid, 0.0);
  const auto ahead = frontier_at(grid, 2.0, 0.0);
  EXPECT_NEAR(curiosity.bonus(ahead, grid, robot), 10.0 / 0.5, 1e-9);
  curiosity.set_time(curiosity.config().sample_lifetime_s + 1.0);
  EXPECT_EQ(curiosity.bonus(ahead, grid, robot), 0.0) << "too old to count";
  EXPECT_THROW(planner::curiosity_mode_from_string("curious"), std::invalid_argument);
  planner::CuriosityConfig capped = curiosity.config();
  capped.max_bonus = 12.0;
  planner::CuriosityField field_capped(capped);
  field_capped.record(0.5, robot, grid, 0.0);
  EXPECT_EQ(field_capped.bonus(ahead, grid, robot), 12.0) << "10 / 0.5 = 20, capped";
  planner::CuriosityConfig bad;
  bad.view_rays = 0;
  EXPECT_THROW(planner::validate(bad), std::invalid_argument);
}

TEST(Curiosity, TheCheaperFrontierIsTheOneSeenAsNovel) {
  // Two frontiers at the same distance, one in the novel view: the frontier search's cost prefers it.
  const OccupancyGrid grid = open_grid();
  auto curiosity = field();
  const robot::Pose2 robot{0.0, 0.0, 0.0};
  curiosity.record(0.6, robot, grid, 0.0);
  planner::Frontier seen = frontier_at(grid, 2.5, 0.0), unseen = frontier_at(grid, -2.5, 0.0);
  seen.distance_m = unseen.distance_m = 2.5;
  seen.curiosity_bonus = curiosity.bonus(seen, grid, robot);
  unseen.curiosity_bonus = curiosity.bonus(unseen, grid, robot);
  const planner::FrontierConfig costs;
  EXPECT_LT(planner::frontier_cost(seen, grid.resolution_m, costs), planner::frontier_cost(unseen, grid.resolution_m, costs) - 20.0);
}

TEST(Curiosity, RaysOfOneViewEachCarryTheirOwnSsimAndAPlaceSeveralCrossTakesTheLowest) {
  const OccupancyGrid grid = open_grid();
  planner::CuriosityConfig config = field().config();
  config.place_statistic = planner::PlaceStatistic::mean;  // the view must count once, with its lowest ray
  planner::CuriosityField curiosity(config);
  const int rays = config.view_rays;
  // Facing +x: ray 0 looks along the view's right edge (-y), the last ray along its left (+y).
  std::vector<double> ray_ssim(std::size_t(rays), 0.9);
  ray_ssim.front() = 0.7;
  ray_ssim.back() = 0.6;  // the lowest last, so that the camera's own place first takes another
  const robot::Pose2 camera{0.0, 0.0, 0.0};
  curiosity.record(ray_ssim, camera, grid, 1.0);
  curiosity.record(std::vector<double>(std::size_t(rays), 0.9), camera, grid, 2.0);
  const double edge = config.hfov_rad / 2;
  EXPECT_NEAR(*curiosity.ssim_at({3.0 * std::cos(edge), -3.0 * std::sin(edge)}), (0.7 + 0.9) / 2, 1e-12) << "the right edge";
  EXPECT_NEAR(*curiosity.ssim_at({3.0 * std::cos(edge), 3.0 * std::sin(edge)}), (0.6 + 0.9) / 2, 1e-12) << "the left edge";
  EXPECT_NEAR(*curiosity.ssim_at({3.0, 0.0}), 0.9, 1e-12) << "straight ahead";
  EXPECT_NEAR(*curiosity.ssim_at({0.0, 0.0}), (0.6 + 0.9) / 2, 1e-12) << "every ray crosses the camera's own place: its lowest, once per view";
  EXPECT_THROW(curiosity.record(std::vector<double>(std::size_t(rays - 1), 0.9), camera, grid, 3.0), std::invalid_argument);
}
