// The Bullet collision world against analytic geometry.
#include "physics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "../support/test_worlds.hpp"
#include "geometry.hpp"
#include "scene.hpp"

using namespace vemx::sim;
using vemx::robot::Pose2;

namespace {

constexpr double kLaserHeight = 0.17;
constexpr double kRange = 3.5;

/// Distance along a ray to an upright box (a rectangle in the plane) grown by `grow_m` on every side, or
/// infinity. Slab method in the box frame.
double ray_box_distance(Vec2 origin, double yaw, const Part& box, double grow_m) {
  const Vec2 o = rotate(sub(origin, box.center), -box.yaw_rad);
  const Vec2 d = rotate({std::cos(yaw), std::sin(yaw)}, -box.yaw_rad);
  double t_near = -1e300, t_far = 1e300;
  const double half[2] = {box.size_m[0] / 2 + grow_m, box.size_m[1] / 2 + grow_m};
  const double oc[2] = {o.x, o.y}, dc[2] = {d.x, d.y};
  for (int axis = 0; axis < 2; ++axis) {
    if (std::abs(dc[axis]) < 1e-15) {
      if (std::abs(oc[axis]) > half[axis]) return INFINITY;
      continue;
    }
    double t0 = (-half[axis] - oc[axis]) / dc[axis], t1 = (half[axis] - oc[axis]) / dc[axis];
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
  }
  if (t_near > t_far || t_far < 0) return INFINITY;
  return t_near >= 0 ? t_near : INFINITY;  // origins are outside every box
}

std::string boxes_yaml() {
  return vemx::test::square_room_yaml(
      "objects:\n"
      "  - {kind: box, center: [0.8, 0.7], size_m: [0.4, 0.3, 1.0], yaw_rad: 0.3, surface: crate}\n"
      "  - {kind: box, center: [-0.9, 0.6], size_m: [0.5, 0.5, 1.0], yaw_rad: 0.785398, surface: crate}\n"
      "  - {kind: box, center: [0.2, -1.0], size_m: [0.9, 0.2, 1.0], yaw_rad: -1.1, surface: crate}\n"
      "  - {kind: box, center: [-1.2, -1.1], size_m: [0.3, 0.3, 1.0], surface: crate}\n");
}

}  // namespace

TEST(Physics, RayHitsAWallAtItsKnownDistance) {
  const World world = parse_world(vemx::test::square_room_yaml(), "square.yaml");
  Physics physics(world, 0.105, 0.192);
  // Inner wall faces at +-1.95 m.
  EXPECT_NEAR(physics.cast_ray({0, 0, kLaserHeight}, 0.0, kRange), 1.95, 0.01);
  EXPECT_NEAR(physics.cast_ray({0, 0, kLaserHeight}, std::numbers::pi / 2, kRange), 1.95, 0.01);
  EXPECT_NEAR(physics.cast_ray({0.5, 0, kLaserHeight}, std::numbers::pi, kRange), 2.45, 0.01);
  EXPECT_NEAR(physics.cast_ray({0, 0, kLaserHeight}, std::numbers::pi / 4, kRange), 1.95 * std::numbers::sqrt2, 0.01);
  EXPECT_LT(physics.cast_ray({0, 0, kLaserHeight}, 0.0, 1.0), 0.0) << "a wall beyond the range is no return";
  EXPECT_LT(physics.cast_ray({0, 0, 2.0}, 0.0, kRange), 0.0) << "a ray above the 1.5 m walls hits nothing";
}

TEST(Physics, TenThousandBeamsMatchTheAnalyticBoxes) {
  const World world = parse_world(boxes_yaml(), "boxes.yaml");
  Physics physics(world, 0.105, 0.192);
  std::vector<Part> boxes;
  for (const Wall& wall : world.walls) boxes.push_back(wall_part(wall));
  for (const StaticObject& object : world.objects) boxes.push_back(object.parts[0]);

  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> coordinate(-1.9, 1.9), angle(-std::numbers::pi, std::numbers::pi), graze(0.0015, 0.01);
  int beams = 0, false_hits = 0, missed = 0;
  double worst = 0;
  while (beams < 10000) {
    const Vec2 origin{coordinate(rng), coordinate(rng)};
    bool inside = false;  // origins lie outside every box, with a centimetre to spare
    for (const Part& box : boxes) {
      const Vec2 local = rotate(sub(origin, box.center), -box.yaw_rad);
      inside |= std::abs(local.x) <= box.size_m[0] / 2 + 0.01 && std::abs(local.y) <= box.size_m[1] / 2 + 0.01;
    }
    if (inside) continue;
    // Half the beams at random, half aimed just past a box corner: where float Bullet reported false hits.
    double yaw = angle(rng);
    if (beams % 2 == 1) {
      const Part& box = world.objects[std::size_t(beams / 2) % world.objects.size()].parts[0];
      const int corner = int(rng() % 4);
      const Vec2 local{(corner & 1 ? 0.5 : -0.5) * box.size_m[0], (corner & 2 ? 0.5 : -0.5) * box.size_m[1]};
      const Vec2 to = sub(add(box.center, rotate(local, box.yaw_rad)), origin);
      yaw = std::atan2(to.y, to.x) + (rng() % 2 ? 1 : -1) * graze(rng) / std::hypot(to.x, to.y);
    }
    // A beam passing within a millimetre of a box may hit or miss it (any sensor has a beam width): the
    // return must lie between the distances to the boxes grown and shrunk by 1 mm.
    double nearest = INFINITY, exact = INFINITY, farthest = INFINITY;
    for (const Part& box : boxes) {
      nearest = std::min(nearest, ray_box_distance(origin, yaw, box, +0.001));
      exact = std::min(exact, ray_box_distance(origin, yaw, box, 0.0));
      farthest = std::min(farthest, ray_box_distance(origin, yaw, box, -0.001));
    }
    if (nearest > kRange) nearest = INFINITY;
    if (farthest > kRange) farthest = INFINITY;
    const double returned = physics.cast_ray({origin.x, origin.y, kLaserHeight}, yaw, kRange);
    const double measured = returned < 0 ? INFINITY : returned;
    ++beams;
    if (measured < nearest - 0.01) {
      ++false_hits;
      ADD_FAILURE() << "false hit from (" << origin.x << ", " << origin.y << ") at yaw " << yaw << ": " << measured << " m, expected at least "
                    << nearest << " m";
    } else if (measured > farthest + 0.01) {
      ++missed;
      ADD_FAILURE() << "missed hit from (" << origin.x << ", " << origin.y << ") at yaw " << yaw << ": " << measured << " m, expected at most "
                    << farthest << " m";
    }
    // Away from edges (the grown and shrunk boxes agree within 5 mm) the range is exact to well below 1 mm.
    if (std::isfinite(measured) && farthest - nearest < 0.005) worst = std::max(worst, std::abs(measured - exact));
  }
  EXPECT_EQ(false_hits, 0);
  EXPECT_EQ(missed, 0);
  EXPECT_LT(worst, 0.001) << "worst range error over 10k beams";
}

TEST(Physics, RobotCylinderCollidesOnlyWhenPenetrating) {
  const World world = parse_world(vemx::test::square_room_yaml(), "square.yaml");
  Physics physics(world, 0.105, 0.192);
  EXPECT_FALSE(physics.robot_collides({0, 0, 0}));
  EXPECT_FALSE(physics.robot_collides({1.95 - 0.106, 0, 0}));
  EXPECT_TRUE(physics.robot_collides({1.95 - 0.100, 0, 0}));
  EXPECT_TRUE(physics.robot_collides({0, -1.95 + 0.09, 1.0}));
  EXPECT_FALSE(physics.robot_collides({5, 5, 0})) << "outside the walls nothing is there";
}
