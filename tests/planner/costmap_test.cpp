#include "vemx/planner/costmap.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../support/ascii_grid.hpp"

using namespace vemx;
using planner::Cell;

TEST(DistanceTransform, MatchesBruteForce) {
  std::mt19937 rng(3);
  const int w = 37, h = 23;
  std::vector<std::uint8_t> sites(std::size_t(w * h));
  std::vector<Cell> list;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (rng() % 40 == 0) {
        sites[std::size_t(y * w + x)] = 1;
        list.push_back({x, y});
      }
  const std::vector<float> d = planner::distance_transform(w, h, sites);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double best = INFINITY;
      for (const Cell s : list) best = std::min(best, std::hypot(s.x - x, s.y - y));
      ASSERT_NEAR(d[std::size_t(y * w + x)], best, 1e-4) << x << "," << y;
    }
}

TEST(DistanceTransform, NoSitesIsInfinite) {
  const std::vector<float> d = planner::distance_transform(4, 3, std::vector<std::uint8_t>(12, 0));
  for (float v : d) EXPECT_TRUE(std::isinf(v));
}

TEST(Costmap, LethalWithinRadiusPlusMarginAndCheaperFurtherOut) {
  // A wall along x = 0 (column 0); cells at 5 cm.
  std::vector<std::string> rows(21, "#" + std::string(30, '.'));
  const planner::Costmap map(test::ascii_grid(rows), planner::CostmapConfig{});
  // Lethal below 0.105 + 0.05 = 0.155 m of clearance: columns 1..3 (0.05, 0.10, 0.15 m).
  for (int x = 1; x <= 3; ++x) EXPECT_FALSE(map.traversable({x, 10})) << x;
  EXPECT_TRUE(map.traversable({4, 10}));
  EXPECT_FLOAT_EQ(map.clearance_m({4, 10}), 0.2f);
  EXPECT_GT(map.multiplier({4, 10}), map.multiplier({6, 10}));
  EXPECT_GT(map.multiplier({6, 10}), map.multiplier({9, 10}));
  EXPECT_FLOAT_EQ(map.multiplier({20, 10}), 1.0f) << "beyond the inflation radius";
  EXPECT_FALSE(map.traversable({0, 10}));
}

TEST(Costmap, UnknownCellsAreNotTraversable) {
  const planner::Costmap map(test::ascii_grid({"??????????", "??????????", "??????????"}), planner::CostmapConfig{});
  EXPECT_FALSE(map.traversable({5, 1}));
}
