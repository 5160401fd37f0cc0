#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "../support/test_worlds.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

using namespace vemx;
using robot::Pose2;

namespace {

constexpr double kPi = std::numbers::pi;

sim::SimConfig camera(Pose2 start, int size = 64, int channels = 1) {
  sim::SimConfig config;
  config.start_pose = start;
  config.camera.width = config.camera.height = size;
  config.camera.channels = channels;
  return config;
}

/// Mean absolute difference of horizontally adjacent pixels: texture and edges, not brightness.
/// The message sim::validate refuses the config with (a sim::ConfigError), or "taken".
std::string config_refusal(const sim::SimConfig& config) {
  try {
    sim::validate(config);
  } catch (const sim::ConfigError& e) {
    return e.what();
  }
  return "taken";
}

double gradient_energy(const robot::Image& image) {
  double sum = 0;
  for (int r = 0; r < image.height; ++r)
    for (int c = 1; c < image.width; ++c) sum += std::abs(int(image.at(r, c)) - int(image.at(r, c - 1)));
  return sum / double(image.height * (image.width - 1));
}

int changed_pixels(const robot::Image& a, const robot::Image& b) {
  int n = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) n += a.pixels[i] != b.pixels[i];
  return n;
}

/// How many of `pairs` consecutive 10 Hz frames differ, the robot standing still.
int changing_frame_pairs(sim::SimRobot& robot, int pairs) {
  robot::Image previous = robot.observe().image;
  int changed = 0;
  for (int i = 0; i < pairs; ++i) {
    robot.advance(0.1);
    const robot::Image current = robot.observe().image;
    changed += changed_pixels(previous, current) > 0;
    previous = current;
  }
  return changed;
}

}  // namespace

TEST(Camera, GreyFrameShadesFloorSkyAndWallAsTheLightingModelSays) {
  // From the hall's centre looking north: sky above the 1.5 m wall 5 m away, the wall, then the floor.
  sim::SimRobot robot(sim::load_world("eight_rooms_empty"), camera({0, 0, kPi / 2}));
  const robot::Image image = robot.observe().image;
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 64);
  ASSERT_EQ(image.channels, 1);
  ASSERT_EQ(image.pixels.size(), 64u * 64u);
  // Expected 8-bit levels: sky luma 0.299 * 0.55 + 0.587 * 0.6 + 0.114 * 0.65 = 0.5907; floor 0.5 * (0.45 + 0.55 * 0.8419) = 0.4565; wall facing -y gets
  // no diffuse light: 0.78 * 0.45 = 0.351.
  EXPECT_NEAR(image.at(0, 32), 151, 1);
  EXPECT_NEAR(image.at(63, 32), 116, 1);
  EXPECT_NEAR(image.at(30, 32), 90, 1);
  // The row order is top first: the horizon (camera at 0.1 m) lies just below the middle row.
  EXPECT_NE(image.at(0, 32), image.at(63, 32));
}

TEST(Camera, RgbFramesHaveThreeChannelsAndConfigurableSize) {
  sim::SimRobot robot(sim::load_world("eight_rooms"), camera({2.5, 6.0, kPi / 2}, 256, 3));
  const robot::Image image = robot.observe().image;
  EXPECT_EQ(image.width, 256);
  EXPECT_EQ(image.height, 256);
  EXPECT_EQ(image.channels, 3);
  ASSERT_EQ(image.pixels.size(), 256u * 256u * 3u);
  // Vegetation is green: somewhere green clearly dominates red and blue.
  int green = 0;
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) green += image.at(r, c, 1) > image.at(r, c, 0) + 20 && image.at(r, c, 1) > image.at(r, c, 2) + 20;
  EXPECT_GT(green, 1000);
}

TEST(Camera, FrameFacingAnAnomalyDiffersFromOneFacingAPlainWall) {
  sim::SimRobot robot(sim::load_world("eight_rooms"), camera({0, 0, 0}));
  // Inside the vegetation room facing its trees, and inside the plain room beside it facing its back wall.
  const robot::Image trees = robot.render_from({2.5, 6.5, kPi / 2});
  const robot::Image plain = robot.render_from({-2.5, 6.5, kPi / 2});
  EXPECT_GT(changed_pixels(trees, plain), 64 * 64 / 4);
  EXPECT_GT(gradient_energy(trees), 4.0 * gradient_energy(plain)) << "trees " << gradient_energy(trees) << " plain " << gradient_energy(plain);
  // Each anomaly kind looks unlike the plain room.
  const robot::Image people = robot.render_from({-5.6, 2.5, kPi});
  const robot::Image objects = robot.render_from({-2.5, -6.0, -kPi / 2});
  EXPECT_GT(gradient_energy(people), 2.0 * gradient_energy(plain));
  EXPECT_GT(gradient_energy(objects), 2.0 * gradient_energy(plain));
}

TEST(Camera, MovingActorsChangeConsecutiveFramesAStaticSceneDoesNot) {
  // Looking into the room with the moving people, standing still.
  sim::SimRobot people(sim::load_world("eight_rooms"), camera({-5.6, 2.5, kPi}));
  EXPECT_GE(changing_frame_pairs(people, 20), 18);
  sim::SimRobot objects(sim::load_world("eight_rooms"), camera({5.6, -2.5, 0}));
  EXPECT_EQ(changing_frame_pairs(objects, 20), 20);
  // The plain room and the vegetation room hold still.
  sim::SimRobot plain(sim::load_world("eight_rooms"), camera({-2.5, 6.0, kPi / 2}));
  EXPECT_EQ(changing_frame_pairs(plain, 20), 0);
  sim::SimRobot trees(sim::load_world("eight_rooms"), camera({2.5, 6.0, kPi / 2}));
  EXPECT_EQ(changing_frame_pairs(trees, 20), 0);
}

TEST(Camera, NoisyTvShowsNewNoiseEveryFrame) {
  sim::SimRobot robot(sim::load_world("noisy_tv"), camera({2.5, 6.5, kPi / 2}));
  EXPECT_EQ(changing_frame_pairs(robot, 10), 10);
  // Seeded: another robot with the same seed sees the same noise.
  sim::SimRobot a(sim::load_world("noisy_tv"), camera({2.5, 6.5, kPi / 2}));
  sim::SimRobot b(sim::load_world("noisy_tv"), camera({2.5, 6.5, kPi / 2}));
  EXPECT_EQ(a.observe().image.pixels, b.observe().image.pixels);
  sim::SimConfig other = camera({2.5, 6.5, kPi / 2});
  other.seed = 1;
  sim::SimRobot c(sim::load_world("noisy_tv"), other);
  EXPECT_GT(changed_pixels(a.render_from({2.5, 6.5, kPi / 2}), c.render_from({2.5, 6.5, kPi / 2})), 100);
}

TEST(Camera, SeveralRobotsRenderIndependently) {
  sim::SimRobot a(sim::load_world("eight_rooms"), camera({0, 0, 0}));
  sim::SimRobot b(sim::load_world("eight_rooms_empty"), camera({0, 0, 0}));
  const robot::Image first = a.render_from({2.5, 6.0, kPi / 2});
  b.render_from({2.5, 6.0, kPi / 2});
  EXPECT_EQ(a.render_from({2.5, 6.0, kPi / 2}).pixels, first.pixels);
}

namespace {
/// The first and last rows of column 32 at the wall's level, from the hall's centre looking north.
std::pair<int, int> wall_rows(const sim::CameraConfig& geometry) {
  sim::SimConfig config = camera({0, 0, kPi / 2});
  config.camera.mount_height_m = geometry.mount_height_m;
  config.camera.pitch_rad = geometry.pitch_rad;
  config.camera.sensor_aspect = geometry.sensor_aspect;
  const robot::Image image = sim::SimRobot(sim::load_world("eight_rooms_empty"), config).observe().image;
  int first = -1, last = -1;
  for (int r = 0; r < image.height; ++r)
    if (image.at(r, 32) == 90) {
      if (first < 0) first = r;
      last = r;
    }
  return {first, last};
}

/// The rows whose centres a pinhole camera sees the wall in: its face 4.85 m ahead of the lens (the wall at
/// y = 5, 0.1 m thick; the lens 0.1 m ahead of the robot's centre), 1.5 m high, at elevation e a point lies
/// tan(e + pitch) * focal above the middle, the vertical focal 32 / tan(hfov / 2) times the sensor's aspect.
std::pair<int, int> expected_wall_rows(double height_m, double pitch_rad, double aspect) {
  const double focal = 32.0 / std::tan(sim::CameraConfig{}.hfov_rad / 2) * aspect;
  const double top = 32.0 - focal * std::tan(std::atan((1.5 - height_m) / 4.85) + pitch_rad);
  const double bottom = 32.0 - focal * std::tan(-std::atan(height_m / 4.85) + pitch_rad);
  return {int(std::ceil(top - 0.5)), int(std::floor(bottom - 0.5))};
}
}  // namespace

TEST(Camera, HeightPitchAndSensorAspectMoveTheWallAsAPinholeCameraWould) {
  sim::CameraConfig geometry;
  EXPECT_EQ(wall_rows(geometry), expected_wall_rows(0.1, 0.0, 1.0));
  geometry.pitch_rad = 0.174;  // the paper code's robot: tilted down, so the wall rises in the frame
  EXPECT_EQ(wall_rows(geometry), expected_wall_rows(0.1, 0.174, 1.0));
  EXPECT_LT(wall_rows(geometry).second, expected_wall_rows(0.1, 0.0, 1.0).second - 5);
  geometry.mount_height_m = 0.15;
  EXPECT_EQ(wall_rows(geometry), expected_wall_rows(0.15, 0.174, 1.0));
  geometry = {};
  geometry.sensor_aspect = 4.0 / 3.0;  // a 320x240 sensor squashed into the square: taller walls
  EXPECT_EQ(wall_rows(geometry), expected_wall_rows(0.1, 0.0, 4.0 / 3.0));
}

TEST(Camera, PitchAndSensorAspectOutOfRangeAreRefusedByName) {
  sim::SimConfig config = camera({0, 0, 0});
  config.camera.pitch_rad = 1.5;
  EXPECT_EQ(config_refusal(config), "camera.pitch_rad: must be in (-1.5, 1.5) rad") << "a 1.5 rad pitch";
  config.camera.pitch_rad = 0.0;
  config.camera.sensor_aspect = 0.2;
  EXPECT_EQ(config_refusal(config), "camera.sensor_aspect: must be 0 (the frame's own) or in [0.25, 4]") << "a 0.2 sensor aspect";
}
