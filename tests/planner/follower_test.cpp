// The path follower driving the simulated robot: it reaches goals within its limits.
#include "vemx/planner/follower.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "../support/test_worlds.hpp"
#include "vemx/planner/occupancy_map.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

using namespace vemx;

namespace {

sim::SimConfig blind(robot::Pose2 start) {
  sim::SimConfig c;
  c.camera.enabled = false;
  c.start_pose = start;
  return c;
}

planner::Path straight_path(planner::Point2 a, planner::Point2 b) {
  planner::Path path;
  const int n = int(std::ceil(std::hypot(b.x - a.x, b.y - a.y) / 0.05));
  for (int i = 0; i <= n; ++i) path.points.push_back({a.x + (b.x - a.x) * i / n, a.y + (b.y - a.y) * i / n});
  return path;
}

}  // namespace

TEST(PathFollower, ReachesAGoalInAnEmptyWorld) {
  sim::SimRobot robot(sim::parse_world(test::square_room_yaml(), "square.yaml"), blind({-1.2, -1.2, std::numbers::pi}));
  // Facing away from the goal: it must turn on the spot, then drive.
  planner::PathFollower follower({}, robot.limits());
  follower.set_path(straight_path({-1.2, -1.2}, {1.2, 1.0}));
  double max_speed = 0, max_turn = 0;
  int ticks = 0;
  for (; ticks < 600 && !follower.reached(robot.observe().odom_pose); ++ticks) {
    const robot::Observation obs = robot.observe();
    const robot::Twist cmd = follower.compute(obs.odom_pose, obs.scan, 0.1);
    max_speed = std::max(max_speed, std::abs(cmd.linear_mps));
    max_turn = std::max(max_turn, std::abs(cmd.angular_radps));
    robot.command(cmd);
    robot.advance(0.1);
  }
  EXPECT_TRUE(follower.reached(robot.true_pose())) << "after " << ticks << " ticks";
  EXPECT_LE(std::hypot(robot.true_pose().x_m - 1.2, robot.true_pose().y_m - 1.0), 0.15);
  EXPECT_LT(ticks, 450) << "3.25 m at 0.11 m/s plus a half turn takes about 32 s";
  EXPECT_LE(max_speed, 0.11 + 1e-12);
  EXPECT_LE(max_turn, 2.84 + 1e-12);
  EXPECT_EQ(robot.bumps(), 0u);
}

TEST(PathFollower, TurnsNoFasterThanItsTurnLimitAndStillArrives) {
  sim::SimRobot robot(sim::parse_world(test::square_room_yaml(), "square.yaml"), blind({-1.2, -1.2, std::numbers::pi}));
  planner::FollowerConfig config;
  config.max_turn_radps = 0.5;  // the paper's navigation
  planner::PathFollower follower(config, robot.limits());
  follower.set_path(straight_path({-1.2, -1.2}, {1.2, 1.0}));
  double max_turn = 0;
  int ticks = 0;
  for (; ticks < 600 && !follower.reached(robot.observe().odom_pose); ++ticks) {
    const robot::Observation obs = robot.observe();
    const robot::Twist cmd = follower.compute(obs.odom_pose, obs.scan, 0.1);
    max_turn = std::max(max_turn, std::abs(cmd.angular_radps));
    robot.command(cmd);
    robot.advance(0.1);
  }
  EXPECT_TRUE(follower.reached(robot.true_pose())) << "after " << ticks << " ticks";
  EXPECT_DOUBLE_EQ(max_turn, 0.5) << "the turn on the spot at the limit, never above";
  EXPECT_EQ(planner::PathFollower::turn_limited(robot.limits(), {}).max_angular_radps, 2.84) << "0: the robot's own limit";
  config.max_turn_radps = 5.0;
  EXPECT_EQ(planner::PathFollower::turn_limited(robot.limits(), config).max_angular_radps, 2.84) << "never above the robot's";
}

TEST(PathFollower, ChangesSpeedNoFasterThanTheAccelerationLimits) {
  robot::MotionLimits limits;
  planner::PathFollower follower({}, limits);
  follower.set_path(straight_path({0, 0}, {2, 0}));
  robot::LaserScan empty;
  const robot::Twist first = follower.compute({0, 0, 0}, empty, 0.01);
  EXPECT_NEAR(first.linear_mps, limits.max_linear_accel_mps2 * 0.01, 1e-12);
}

TEST(PathFollower, StopsForAnObstacleAheadAndSaysSo) {
  robot::MotionLimits limits;
  planner::PathFollower follower({}, limits);
  follower.set_path(straight_path({0, 0}, {2, 0}));
  robot::LaserScan scan;
  scan.angle_increment_rad = 2 * std::numbers::pi / 360;
  scan.ranges_m.assign(360, robot::LaserScan::no_return);
  scan.ranges_m[0] = 0.18f;  // something 7.5 cm in front of the 0.105 m radius
  robot::Twist cmd;
  for (int i = 0; i < 20; ++i) cmd = follower.compute({0, 0, 0}, scan, 0.1);
  EXPECT_TRUE(follower.blocked());
  EXPECT_EQ(cmd.linear_mps, 0.0);
  scan.ranges_m[0] = robot::LaserScan::no_return;
  follower.compute({0, 0, 0}, scan, 0.1);
  EXPECT_FALSE(follower.blocked());
}
