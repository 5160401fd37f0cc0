#include "vemx/planner/frontier.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "../support/ascii_grid.hpp"

using namespace vemx;
using planner::Cell;

namespace {

constexpr double kRes = 0.1;  // coarse cells keep the drawings small: min_frontier_size 0.5 m = 5 cells

std::vector<planner::Frontier> frontiers_of(const std::vector<std::string>& rows, robot::Pose2 robot, planner::FrontierConfig config = {}) {
  const planner::Costmap costmap(test::ascii_grid(rows, kRes), planner::CostmapConfig{});
  const auto field = planner::dijkstra(costmap, costmap.grid().cell_at({robot.x_m, robot.y_m}));
  return planner::find_frontiers(costmap, field, robot, config);
}

// An L-shaped corridor: up from the bottom, then right to an open (unknown) end.
const std::vector<std::string> kCorridor = {
    "###################", "#.................?", "#.................?", "#.................?", "#.................?", "#.................?",
    "#.....#############", "#.....#????????????", "#.....#????????????", "#.....#????????????", "#.....#????????????", "#######????????????",
};

}  // namespace

TEST(Frontiers, LShapedCorridorHasOneFrontierAtItsOpenEnd) {
  const auto found = frontiers_of(kCorridor, {0.35, 0.35, 0.0});
  ASSERT_EQ(found.size(), 1u);
  const planner::Frontier& f = found[0];
  EXPECT_EQ(f.cells.size(), 5u);
  EXPECT_NEAR(f.size_m, 0.5, 1e-9);
  // The open end is column 18, rows 1..5 from the top (grid rows 6..10): centroid at x 1.85, y 0.85.
  EXPECT_NEAR(f.centroid.x, 1.85, 1e-9);
  EXPECT_NEAR(f.centroid.y, 0.85, 1e-9);
  EXPECT_NEAR(f.goal.x, 1.75, 1e-9) << "the reachable cell beside the frontier nearest its centroid";
  EXPECT_NEAR(f.goal.y, 0.85, 1e-9);
  // Measured along the corridor (up, then right), not straight across the wall corner.
  const double straight = std::hypot(1.75 - 0.35, 0.85 - 0.35);
  EXPECT_GT(f.distance_m, straight + 0.2);
}

TEST(Frontiers, CentroidIsTheMeanOfTheCells) {
  // An irregular frontier: unknown cells along the top and down the right side of an open corner.
  const std::vector<std::string> rows = {
      "???????????", "#.......???", "#........??", "#.........?", "#..........", "#..........", "#..........", "###########",
  };
  const auto found = frontiers_of(rows, {0.35, 0.35, 0.0});
  ASSERT_EQ(found.size(), 1u);
  double sx = 0, sy = 0;
  for (const Cell c : found[0].cells) {
    sx += (c.x + 0.5) * kRes;
    sy += (c.y + 0.5) * kRes;
  }
  EXPECT_NEAR(found[0].centroid.x, sx / double(found[0].cells.size()), 1e-12);
  EXPECT_NEAR(found[0].centroid.y, sy / double(found[0].cells.size()), 1e-12);
  // The first cell counts too (explore_lite's centroid skipped it and leaned towards the origin).
  EXPECT_EQ(found[0].cells.size(), 10u);
}

TEST(Frontiers, ClosedRoomHasNone) {
  const planner::Costmap costmap(test::walled_room(12, 10, kRes), planner::CostmapConfig{});
  const auto field = planner::dijkstra(costmap, {5, 5});
  EXPECT_TRUE(planner::find_frontiers(costmap, field, {0.55, 0.55, 0}, {}).empty());
}

TEST(Frontiers, DoorwayGivesOne) {
  const std::vector<std::string> rows = {
      "??????????????", "#####......###", "#............#", "#............#", "#............#", "#............#", "#............#", "##############",
  };
  const auto found = frontiers_of(rows, {0.35, 0.35, 0.0});
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].cells.size(), 6u);
  EXPECT_NEAR(found[0].centroid.y, 0.75, 1e-9);
  EXPECT_NEAR(found[0].centroid.x, 0.8, 1e-9);
}

TEST(Frontiers, SmallAndUnreachableFrontiersAreDropped) {
  const std::vector<std::string> rows = {
      "#############??????", "#.......#.........?", "#.......#.........?", "#.......#.........?", "#.......#.........?", "#.......#.........?",
      "#.......###########", "#..........?#......", "#...........#......", "#...........#......", "#...........#......", "#############......",
  };
  // The pocket on the right is walled off from the robot; the single unknown cell inside is too small.
  const auto found = frontiers_of(rows, {0.35, 0.35, 0.0});
  EXPECT_TRUE(found.empty()) << found.size();
}

TEST(Frontiers, OrientationTermPrefersTheFrontierAhead) {
  // Two equal openings, left and right of a robot in the middle facing +x.
  const std::vector<std::string> rows = {
      "###############", "?.............?", "?.............?", "?.............?", "?.............?", "?.............?", "###############",
  };
  const robot::Pose2 facing_right{0.75, 0.35, 0.0};
  const auto plain = frontiers_of(rows, facing_right);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_NEAR(plain[0].cost, plain[1].cost, 1e-6) << "without the term, symmetric frontiers cost the same";
  planner::FrontierConfig config;
  config.orientation_scale = 1.0;
  const auto turned = frontiers_of(rows, facing_right, config);
  ASSERT_EQ(turned.size(), 2u);
  EXPECT_GT(turned[0].centroid.x, 0.75) << "the frontier ahead wins";
  EXPECT_NEAR(turned[1].cost - turned[0].cost, std::abs(turned[1].heading_change_rad - turned[0].heading_change_rad), 1e-6);
  EXPECT_NEAR(turned[0].heading_change_rad, 0.0, 1e-9);
  EXPECT_NEAR(turned[1].heading_change_rad, M_PI, 1e-9);
}

TEST(Frontiers, CostFollowsExploreLiteWeights) {
  planner::Frontier f;
  f.distance_m = 4.0;
  f.size_m = 1.5;
  f.heading_change_rad = 0.5;
  f.curiosity_bonus = 0.25;
  planner::FrontierConfig c;  // potential 3, gain 1, orientation 0
  EXPECT_DOUBLE_EQ(planner::frontier_cost(f, 0.05, c), 3.0 * 4.0 * 0.05 - 1.5 - 0.25);
  c.orientation_scale = 2.0;
  EXPECT_DOUBLE_EQ(planner::frontier_cost(f, 0.05, c), 3.0 * 4.0 * 0.05 - 1.5 + 1.0 - 0.25);
}

TEST(GoalBlacklist, EntriesCoverARadiusAndExpire) {
  planner::GoalBlacklist blacklist(0.5, 30.0);
  blacklist.add({1.0, 1.0}, 10.0);
  EXPECT_TRUE(blacklist.contains({1.3, 1.3}, 20.0));
  EXPECT_FALSE(blacklist.contains({1.5, 1.5}, 20.0)) << "0.71 m away is outside the radius";
  EXPECT_TRUE(blacklist.contains({1.0, 1.0}, 39.9));
  EXPECT_FALSE(blacklist.contains({1.0, 1.0}, 40.0)) << "expired after 30 s";
  EXPECT_EQ(blacklist.size(), 1u);
  EXPECT_EQ(blacklist.expire(40.0), 0u);
  EXPECT_EQ(blacklist.size(), 0u);
}
