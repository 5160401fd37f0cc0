#include "vemx/robot/types.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using vemx::robot::normalize_angle;

TEST(NormalizeAngle, MapsIntoHalfOpenInterval) {
  constexpr double pi = std::numbers::pi;
  EXPECT_DOUBLE_EQ(normalize_angle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(normalize_angle(pi), pi);
  EXPECT_DOUBLE_EQ(normalize_angle(-pi), pi);  // -pi is outside (-pi, pi]
  EXPECT_NEAR(normalize_angle(3 * pi / 2), -pi / 2, 1e-12);
  EXPECT_NEAR(normalize_angle(-5 * pi / 2), -pi / 2, 1e-12);
  EXPECT_NEAR(normalize_angle(20 * pi + 0.25), 0.25, 1e-9);
}

TEST(Image, IndexesRowMajorInterleaved) {
  vemx::robot::Image image{2, 2, 3, 0.0, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}};
  EXPECT_EQ(image.size_bytes(), 12u);
  EXPECT_EQ(image.at(1, 0, 2), 8);
  EXPECT_EQ(image.at(0, 1, 0), 3);
}
