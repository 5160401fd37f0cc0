#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_backend/drive.hpp"
#include "vemx/sim_backend/wander.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "../support/test_worlds.hpp"

using namespace vemx;
using robot::Pose2;
using robot::Twist;

namespace {

sim::SimConfig blind_config(Pose2 start) {
  sim::SimConfig config;
  config.camera.enabled = false;
  config.start_pose = start;
  return config;
}

sim::World square_room() { return sim::parse_world(test::square_room_yaml(), "square.yaml"); }

void drive(sim::SimRobot& robot, Twist twist, double seconds) {
  robot.command(twist);
  for (int i = 0; i < int(std::lround(seconds * 10)); ++i) robot.advance(0.1);
}

/// FNV-1a over everything a robot observed.
struct Hash {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  void observation(const robot::Observation& o) {
    bytes(&o.stamp_s, sizeof o.stamp_s);
    bytes(&o.odom_pose, sizeof o.odom_pose);
    bytes(&o.twist, sizeof o.twist);
    bytes(&o.bumps, sizeof o.bumps);
    bytes(o.scan.ranges_m.data(), o.scan.ranges_m.size() * sizeof(float));
    bytes(o.image.pixels.data(), o.image.pixels.size());
  }
};

std::uint64_t run_hash(std::uint64_t seed, double laser_noise) {
  sim::SimConfig config;
  config.seed = seed;
  config.laser.noise_stddev_m = laser_noise;
  config.odometry.linear_drift_stddev = 0.02;
  sim::SimRobot robot(sim::load_world("eight_rooms"), config);
  std::mt19937_64 commands(99);
  Hash hash;
  for (int tick = 0; tick < 100; ++tick) {
    hash.observation(robot.observe());
    robot.command({double(commands() % 1000) / 1000.0 * 0.11, (double(commands() % 1000) / 500.0 - 1.0) * 1.5});
    robot.advance(0.1);
  }
  return hash.h;
}

}  // namespace

TEST(SimRobot, ClockIsLockstep) {
  sim::SimRobot robot(square_room(), blind_config({0, 0, 0}));
  EXPECT_EQ(robot.clock_mode(), robot::ClockMode::lockstep);
  EXPECT_EQ(robot.now_s(), 0.0);
  for (int i = 0; i < 10; ++i) robot.advance(0.1);
  EXPECT_DOUBLE_EQ(robot.now_s(), 1.0);
  for (int i = 0; i < 7190; ++i) robot.advance(0.1);
  EXPECT_DOUBLE_EQ(robot.now_s(), 720.0) << "12 minutes of ticks do not drift";
  EXPECT_DOUBLE_EQ(robot.observe().stamp_s, 720.0);
}

TEST(SimRobot, TheClockFollowsPeriodsShorterThanASubstepOrNotAMultipleOfOne) {
  // A trial at tick_hz 100 advances 0.01 s a tick, below the 50 Hz physics' 0.02 s substep; at tick_hz 20,
  // 0.05 s, two and a half substeps. The clock follows each period, and the robot moves as it would at 10 Hz.
  sim::SimRobot reference(square_room(), blind_config({-1.5, 0, 0}));
  drive(reference, {0.1, 0.0}, 10.0);
  ASSERT_GT(reference.true_pose().x_m, -1.5 + 0.9) << "it drove";
  for (const int hz : {100, 20, 30, 5}) {
    sim::SimRobot robot(square_room(), blind_config({-1.5, 0, 0}));
    robot.command({0.1, 0.0});
    for (int i = 0; i < 10 * hz; ++i) robot.advance(1.0 / hz);
    EXPECT_NEAR(robot.now_s(), 10.0, 1e-9) << hz << " Hz";
    EXPECT_NEAR(robot.observe().stamp_s, 10.0, 1e-9) << hz << " Hz";
    EXPECT_NEAR(robot.true_pose().x_m, reference.true_pose().x_m, 0.02 * 0.1 + 1e-9) << hz << " Hz: at most one substep's travel apart";
  }
  sim::SimRobot robot(square_room(), blind_config({0, 0, 0}));
  robot.advance(0.01);
  EXPECT_DOUBLE_EQ(robot.now_s(), 0.01) << "half a substep: the clock moves, the physics waits";
  robot.advance(0.01);
  EXPECT_DOUBLE_EQ(robot.now_s(), 0.02);
}

TEST(SimRobot, SpeedIsLimitedToTheConfiguredTopSpeed) {
  sim::SimRobot robot(square_room(), blind_config({-1.5, 0, 0}));
  drive(robot, {1.0, 0.0}, 10.0);
  const robot::Observation o = robot.observe();
  EXPECT_DOUBLE_EQ(o.twist.linear_mps, 0.11);
  // 10 s at 0.11 m/s less the acceleration ramp (0.11 m/s at 2.5 m/s^2: 2.4 mm lost).
  EXPECT_NEAR(robot.true_pose().x_m, -1.5 + 1.1 - 0.11 * 0.11 / (2 * 2.5), 0.002);
  EXPECT_EQ(robot.bumps(), 0u);

  drive(robot, {0.0, 10.0}, 1.0);
  EXPECT_DOUBLE_EQ(robot.observe().twist.angular_radps, 2.84);
  EXPECT_DOUBLE_EQ(robot.observe().twist.linear_mps, 0.0);
}

TEST(SimRobot, OdometryIsGroundTruthByDefaultAndDriftsWhenAsked) {
  sim::SimRobot exact(square_room(), blind_config({0, 0, 0}));
  drive(exact, {0.1, 0.3}, 5.0);
  const Pose2 truth = exact.true_pose(), odom = exact.observe().odom_pose;
  EXPECT_EQ(odom.x_m, truth.x_m);
  EXPECT_EQ(odom.y_m, truth.y_m);
  EXPECT_EQ(odom.yaw_rad, truth.yaw_rad);

  sim::SimConfig config = blind_config({0, 0, 0});
  config.odometry.linear_drift_stddev = 0.1;
  config.odometry.angular_drift_stddev = 0.1;
  sim::SimRobot drifting(square_room(), config);
  drive(drifting, {0.1, 0.3}, 5.0);
  EXPECT_NEAR(drifting.true_pose().x_m, truth.x_m, 1e-12) << "drift changes the estimate, not the motion";
  EXPECT_GT(std::hypot(drifting.observe().odom_pose.x_m - truth.x_m, drifting.observe().odom_pose.y_m - truth.y_m), 1e-4);
}

TEST(SimRobot, CollisionStopsTheRobotAndCountsOneBump) {
  sim::SimRobot robot(square_room(), blind_config({0, 0, 0}));
  drive(robot, {0.11, 0.0}, 30.0);  // far enough to reach the wall at x = 1.95
  const double stop_x = robot.true_pose().x_m;
  EXPECT_LE(stop_x, 1.95 - 0.105);
  EXPECT_GT(stop_x, 1.95 - 0.105 - 0.11 / 50.0 - 0.001) << "stops within one substep of contact";
  EXPECT_EQ(robot.bumps(), 1u) << "pressing on against the wall is one bump";
  EXPECT_EQ(robot.observe().bumps, 1u);
  EXPECT_EQ(robot.observe().twist.linear_mps, 0.0);

  drive(robot, {-0.11, 0.0}, 2.0);
  EXPECT_LT(robot.true_pose().x_m, stop_x - 0.15);
  drive(robot, {0.11, 0.0}, 5.0);
  EXPECT_EQ(robot.bumps(), 2u) << "driving into it again is a second bump";
  EXPECT_NEAR(robot.true_pose().x_m, stop_x, 0.003);
}

TEST(SimRobot, ScanSeesTheWallsOfTheRoom) {
  sim::SimRobot robot(square_room(), blind_config({0.5, 0, std::numbers::pi / 2}));
  const robot::LaserScan scan = robot.observe().scan;
  ASSERT_EQ(scan.ranges_m.size(), 360u);
  EXPECT_DOUBLE_EQ(scan.range_min_m, 0.12);
  EXPECT_DOUBLE_EQ(scan.range_max_m, 3.5);
  EXPECT_NEAR(scan.ranges_m[0], 1.95, 0.01);                          // ahead (+y)
  EXPECT_NEAR(scan.ranges_m[90], 2.45, 0.01);                         // left (-x)
  EXPECT_NEAR(scan.ranges_m[270], 1.45, 0.01);                        // right (+x)
  EXPECT_NEAR(scan.ranges_m[180], 1.95, 0.01);                        // behind
  EXPECT_NEAR(scan.ranges_m[135], 1.95 * std::numbers::sqrt2, 0.01);  // back-left, to the wall at y = -1.95
}

TEST(SimRobot, BeamsWithoutAReturnAreInfinite) {
  sim::World world = sim::parse_world(test::square_room_yaml(), "square.yaml");
  sim::SimConfig config = blind_config({0, 0, 0});
  config.laser.range_max_m = 1.0;
  sim::SimRobot robot(world, config);
  for (float r : robot.observe().scan.ranges_m) EXPECT_TRUE(std::isinf(r) && r > 0);
}

TEST(SimRobot, LaserNoiseIsSeededGaussian) {
  sim::SimConfig config = blind_config({0, 0, 0});
  config.laser.noise_stddev_m = 0.01;
  sim::SimRobot robot(square_room(), config);
  const robot::LaserScan scan = robot.observe().scan;
  double sum = 0, sum2 = 0;
  // Beams 0 +- 10 degrees see the wall at 1.95 / cos(angle).
  int n = 0;
  for (int i = -10; i <= 10; ++i) {
    const std::size_t k = std::size_t((i + 360) % 360);
    const double err = scan.ranges_m[k] - 1.95 / std::cos(scan.angle_of(k));
    sum += err;
    sum2 += err * err;
    ++n;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_GT(std::sqrt(sum2 / n), 0.003);
  EXPECT_LT(std::sqrt(sum2 / n), 0.02);
  EXPECT_EQ(robot.observe().scan.ranges_m, scan.ranges_m) << "observing twice at one instant draws no new noise";
}

TEST(SimRobot, SameWorldSeedAndCommandsGiveBitIdenticalObservations) {
  const std::uint64_t a = run_hash(5, 0.01), b = run_hash(5, 0.01);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, run_hash(6, 0.01)) << "another seed starts elsewhere";
}

TEST(SimRobot, StartPoseIsDrawnFromTheSpawnRegionBySeed) {
  const sim::World world = sim::load_world("eight_rooms");
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Pose2 p = sim::sample_spawn_pose(world, seed, 0.105);
    EXPECT_TRUE(sim::point_in_polygon({p.x_m, p.y_m}, world.spawn_polygon));
    EXPECT_EQ(world.room_at({p.x_m, p.y_m}), nullptr) << "starts in the central hall";
    const Pose2 again = sim::sample_spawn_pose(world, seed, 0.105);
    EXPECT_EQ(p.x_m, again.x_m);
    EXPECT_EQ(p.yaw_rad, again.yaw_rad);
  }
  EXPECT_NE(sim::sample_spawn_pose(world, 1, 0.105).x_m, sim::sample_spawn_pose(world, 2, 0.105).x_m);
}

TEST(SimRobot, CurrentRoomFollowsTheRobot) {
  sim::SimRobot robot(sim::load_world("eight_rooms"), blind_config({2.5, 4.0, std::numbers::pi / 2}));
  EXPECT_EQ(robot.current_room(), nullptr);
  drive(robot, {0.11, 0.0}, 15.0);  // through the north-east doorway, 1.65 m
  ASSERT_NE(robot.current_room(), nullptr);
  EXPECT_EQ(robot.current_room()->id, "north_east");
  EXPECT_EQ(robot.bumps(), 0u);
}

TEST(SimRobot, ActorsWaitRatherThanWalkIntoTheRobot) {
  const std::string actors =
      "actors:\n"
      "  - {name: slider, kind: box, size_m: [0.3, 0.3, 0.5], surface: crate, path: [[-1.5, 0], [1.5, 0]], loop: false,\n"
      "     speed_mps: 0.5}\n";
  sim::SimRobot robot(sim::parse_world(test::square_room_yaml("objects: []", actors), "slider.yaml"), blind_config({0.5, 0, 0}));
  // The box comes from the left and stops short of the robot; the laser sees it beside the robot.
  for (int i = 0; i < 100; ++i) robot.advance(0.1);
  const robot::LaserScan scan = robot.observe().scan;
  // It waits touching the robot, closer than the laser's 0.12 m minimum: -inf, as REP 117 has it.
  EXPECT_TRUE(std::isinf(scan.ranges_m[180]) && scan.ranges_m[180] < 0) << scan.ranges_m[180];
  EXPECT_NEAR(scan.ranges_m[0], 1.95 - 0.5, 0.01) << "the wall ahead is unaffected";
  EXPECT_EQ(robot.bumps(), 0u) << "being approached is no bump";
}

TEST(SimConfigValidation, NamesTheField) {
  sim::SimConfig config = blind_config({0, 0, 0});
  config.drive.limits.max_linear_mps = 0.5;
  try {
    sim::SimRobot robot(square_room(), config);
    FAIL();
  } catch (const sim::ConfigError& e) {
    EXPECT_STREQ(e.what(), "drive.limits.max_linear_mps: must be positive and at most the hardware's 0.22 m/s");
  }
  config = blind_config({1.96, 0, 0});
  EXPECT_THROW(sim::SimRobot(square_room(), config), sim::ConfigError);
  config = blind_config({0, 0, 0});
  config.camera.channels = 2;
  EXPECT_THROW(sim::SimRobot(square_room(), config), sim::ConfigError);
  sim::SimRobot robot(square_room(), blind_config({0, 0, 0}));
  EXPECT_THROW(robot.advance(-1.0), sim::ConfigError);
  EXPECT_THROW(robot.command({NAN, 0}), sim::ConfigError);
}

TEST(Wander, HoldsEachTurnForAsManySecondsAtThirtyHzAsAtTen) {
  robot::Observation open;  // nothing within the laser's range: the wander only turns as its seed says
  open.scan.angle_increment_rad = 2 * std::numbers::pi / 360;
  open.scan.ranges_m.assign(360, 3.5f);
  const robot::MotionLimits limits;
  sim::Wander at_10hz(7), at_30hz(7, 1.0 / 30.0);
  std::vector<double> turns_10hz, turns_30hz;
  for (int tick = 0; tick < 300; ++tick) turns_10hz.push_back(at_10hz.next(open, limits).angular_radps);
  for (int tick = 0; tick < 900; ++tick) turns_30hz.push_back(at_30hz.next(open, limits).angular_radps);
  for (int tick = 0; tick < 900; ++tick) ASSERT_EQ(turns_30hz[std::size_t(tick)], turns_10hz[std::size_t(tick / 3)]) << "tick " << tick;
  EXPECT_THROW(sim::Wander(7, 0.0), std::invalid_argument);
}

TEST(DriveClips, RefusesACameraRateOutsideItsRange) {
  sim::CameraConfig camera;
  camera.width = camera.height = 16;
  const sim::World world = sim::load_world("eight_rooms_empty");
  for (double hz : {0.0, -10.0, 1000.5}) {
    try {
      sim::drive_clips(world, 1, 1, 1, camera, hz);
      FAIL() << hz << " Hz was taken";
    } catch (const std::invalid_argument& e) {
      EXPECT_STREQ(e.what(), "hz: must be in (0, 1000]");
    }
  }
  EXPECT_EQ(sim::drive_clips(world, 1, 2, 1, camera, 30.0).size(), 2u);
}
