// The motion control in seconds: a small room with one box crossing the camera's view, seen by a robot that
// stands still, scored by the shipped ConvLSTM, beside the same views with the box held still where it is
// (each window made of its newest frame alone: the same scene, nothing moving). The lagged score (the paper
// code's) is lower with the box moving; with no lag, the pair is a frame and its own reconstruction (the
// paper's text, for one frame) and the difference vanishes: that score sees appearance, not motion.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vemx/memory/clip_buffer.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/novelty_score.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_backend/world.hpp"

using namespace vemx;

namespace {

/// A 4 x 4 m room; the box crosses 1.2 m of the view 1.2 m ahead of the robot at 0.45 m/s (a walking pace).
const std::string kRoomWorld =
    "name: one_box\n"
    "floor_surface: floor\n"
    "sky: [0.55, 0.6, 0.65]\n"
    "wall_defaults: {height_m: 1.5, thickness_m: 0.1, surface: wall}\n"
    "surfaces:\n"
    "  - {name: wall, shade: 0.78}\n"
    "  - {name: floor, shade: 0.5}\n"
    "  - {name: crate, color: [0.72, 0.52, 0.3], texture: checker, texture_scale_m: 0.3}\n"
    "walls:\n"
    "  - {from: [-2, -2], to: [2, -2]}\n"
    "  - {from: [2, -2], to: [2, 2]}\n"
    "  - {from: [2, 2], to: [-2, 2]}\n"
    "  - {from: [-2, 2], to: [-2, -2]}\n"
    "rooms: []\n"
    "objects: []\n"
    "actors:\n"
    "  - {name: box, kind: box, size_m: [0.5, 0.5, 0.6], surface: crate, path: [[0.2, -0.6], [0.2, 0.6]], speed_mps: 0.45, pause_s: 0.0, loop: "
    "false}\n"
    "spawn: [[-1.5, -1.5], [1.5, -1.5], [1.5, 1.5], [-1.5, 1.5], [-1.5, -1.5]]\n";

std::unique_ptr<memory::NoveltyModel> shipped_convlstm() {
  model_store::CheckpointFile file = model_store::read_checkpoint_file(std::string(VEMX_SHIPPED_MODELS_DIR) + "/baseline-convlstm.pt");
  return memory::novelty_models().load(file.manifest.architecture, file.manifest.hyperparameters, file.weights);
}

struct MotionControl {
  double moving = 0.0;  ///< the mean score of the windows as seen
  double still = 0.0;   ///< of the same windows, each made of its newest frame alone
};

/// `windows` windows (one every other tick while the box crosses the view) seen from (-1, 0) facing +x.
MotionControl motion_control(memory::NoveltyModel& model, const memory::NoveltyScoreConfig& score, int windows = 12) {
  const sim::World world = sim::parse_world(kRoomWorld, "one_box.yaml");
  sim::SimConfig config;
  config.camera.width = model.frame_width();
  config.camera.height = model.frame_height();
  config.start_pose = robot::Pose2{-1.0, 0.0, 0.0};
  sim::SimRobot robot(world, config);
  memory::ClipBuffer buffer{std::size_t(memory::window_frames(score, model.frames_per_clip()))};
  MotionControl out;
  for (int tick = 0, scored = 0; scored < windows; ++tick) {
    buffer.push(memory::to_grey(robot.observe().image));
    if (buffer.full() && tick % 2 == 0) {
      const memory::Clip window = buffer.clip();
      out.moving += memory::score_window(model, window, score, {}).ssim / windows;
      out.still += memory::score_window(model, memory::Clip(window.size(), window.back()), score, {}).ssim / windows;
      ++scored;
    }
    robot.advance(0.1);
  }
  return out;
}

}  // namespace

TEST(MotionScore, TheLaggedScoreSeesAMovingBoxAndWithNoLagItDoesNot) {
  const auto model = shipped_convlstm();
  memory::NoveltyScoreConfig lagged;
  lagged.kind = memory::ScoreKind::lagged;
  lagged.window_frames = 15;
  lagged.lag_frames = 5;  // 0.5 s at the simulator's 10 Hz
  lagged.scored_frame = 0;
  lagged.align_px = 12;
  const MotionControl seen = motion_control(*model, lagged);
  EXPECT_LT(seen.moving, seen.still - 0.02) << "moving " << seen.moving << ", still " << seen.still;

  memory::NoveltyScoreConfig no_lag = lagged;
  no_lag.lag_frames = 0;
  const MotionControl blind = motion_control(*model, no_lag);
  EXPECT_LT(std::abs(blind.moving - blind.still), 0.005) << "moving " << blind.moving << ", still " << blind.still;
}
