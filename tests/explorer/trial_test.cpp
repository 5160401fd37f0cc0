// Trials end to end on the simulated robot.
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/settings.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "../support/refusal.hpp"
#include "../support/test_worlds.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/memory/ssim.hpp"
#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_host/sim_host.hpp"

#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>

using namespace vemx;

namespace {

using sim_host::rooms_of;

struct Recorder : explorer::TrialObserver {
  int poses = 0, goals = 0, coverage = 0, ends = 0;
  std::vector<std::string> rooms_entered;
  std::string end_reason;
  void on_event(const explorer::TrialEvent& e) override {
    if (std::holds_alternative<explorer::PoseEvent>(e.body)) ++poses;
    if (std::holds_alternative<explorer::GoalEvent>(e.body)) ++goals;
    if (std::holds_alternative<explorer::CoverageEvent>(e.body)) ++coverage;
    if (const auto* r = std::get_if<explorer::RoomEvent>(&e.body); r && r->what == explorer::RoomEvent::What::entered)
      rooms_entered.push_back(r->room_id);
    if (const auto* end = std::get_if<explorer::EndEvent>(&e.body)) {
      ++ends;
      end_reason = end->reason;
    }
  }
};

/// The simulated robot's config with its camera off, for trials that score no frames: of the seed given, or
/// the default one.
sim::SimConfig without_camera(std::optional<std::uint64_t> seed = std::nullopt) {
  sim::SimConfig config;
  if (seed) config.seed = *seed;
  config.camera.enabled = false;
  return config;
}

explorer::TrialReport run(std::uint64_t seed, double minutes, Recorder* recorder, const std::string& world_name = "eight_rooms") {
  const sim::World world = sim::load_world(world_name);
  sim::SimRobot robot(world, without_camera(seed));
  explorer::TrialConfig config;
  config.world = world.name;
  config.seed = seed;
  config.duration_s = minutes * 60.0;
  explorer::Trial trial(config, robot, rooms_of(world));
  if (recorder) trial.add_observer(recorder);
  return trial.run();
}

/// A trial without rooms or camera in a small world, from a seed-0 start in its spawn region.
explorer::TrialReport run_blind(const sim::World& world, const explorer::TrialConfig& config) {
  sim::SimRobot robot(world, without_camera());
  explorer::Trial trial(config, robot, {});
  return trial.run();
}

}  // namespace

TEST(Trial, FourMinutesInEightRoomsEntersARoom) {
  Recorder recorder;
  // Seed 2 starts near the east doorways and maps the hall first; the trial is deterministic.
  const explorer::TrialReport report = run(2, 4.0, &recorder);
  EXPECT_DOUBLE_EQ(report.summary.sim_time_s, 240.0);
  EXPECT_EQ(report.summary.end_reason, "time_limit");
  ASSERT_FALSE(report.rooms.empty());
  EXPECT_FALSE(recorder.rooms_entered.empty());
  EXPECT_EQ(recorder.rooms_entered.front(), report.rooms.front().id);
  EXPECT_EQ(report.summary.bumps, 0u);
  EXPECT_GT(report.summary.path_length_m, 5.0);
  EXPECT_GT(report.summary.coverage_m2, 40.0);
  EXPECT_EQ(report.time_series.size(), 241u) << "1 Hz, both ends included";
  EXPECT_EQ(recorder.poses, 2401);
  EXPECT_GT(recorder.goals, 0);
  EXPECT_GE(recorder.coverage, 200) << "a replan a second";
  EXPECT_EQ(recorder.ends, 1);
  EXPECT_EQ(recorder.end_reason, "time_limit");
}

TEST(Trial, RobotTimeTheTimeLimitAndTheReportFollowTickHz) {
  // tick_hz 100 ticks 0.01 s, below the simulator's 0.02 s physics substep: the robot once never moved and the
  // clock stood still ("0.0 min ... path 0.0 m"); tick_hz 20 reported 0.8 min for a 1-minute trial.
  const sim::World world = sim::load_world("eight_rooms");
  for (const double hz : {5.0, 20.0, 100.0}) {
    sim::SimRobot robot(world, without_camera(3));
    explorer::TrialConfig config;
    config.world = world.name;
    config.seed = 3;
    config.duration_s = 60.0;
    config.tick_hz = hz;
    explorer::Trial trial(config, robot, rooms_of(world));
    Recorder recorder;
    trial.add_observer(&recorder);
    const explorer::TrialReport report = trial.run();
    EXPECT_NEAR(report.summary.sim_time_s, 60.0, 1e-9) << hz << " Hz";
    EXPECT_EQ(report.summary.end_reason, "time_limit") << hz << " Hz";
    EXPECT_GT(report.summary.path_length_m, 2.0) << hz << " Hz: the robot moved";
    EXPECT_EQ(recorder.poses, int(60 * hz) + 1) << hz << " Hz: a pose a tick, both ends included";
    EXPECT_EQ(report.time_series.size(), 61u) << hz << " Hz: the time series stays at 1 Hz";
    EXPECT_NEAR(report.time_series.back().t_s, 60.0, 1e-9) << hz << " Hz";
    EXPECT_EQ(report.settings.at("tick_hz"), explorer::setting_value(config, "tick_hz"));
  }
}

TEST(Trial, SameSeedSameTrial) {
  const auto a = run(4, 0.5, nullptr), b = run(4, 0.5, nullptr);
  ASSERT_EQ(a.path.size(), b.path.size());
  for (std::size_t i = 0; i < a.path.size(); ++i) {
    EXPECT_EQ(a.path[i].x_m, b.path[i].x_m);
    EXPECT_EQ(a.path[i].y_m, b.path[i].y_m);
  }
  EXPECT_EQ(a.final_map.cells, b.final_map.cells);
}

TEST(Trial, ASmallClosedWorldIsExploredCompletely) {
  // The plain square room of the tests: nothing to explore once seen, so the trial ends early as explored.
  explorer::TrialConfig config;
  config.duration_s = 300.0;
  const explorer::TrialReport report = run_blind(sim::parse_world(test::square_room_yaml(), "square.yaml"), config);
  EXPECT_EQ(report.summary.end_reason, "explored");
  EXPECT_LT(report.summary.sim_time_s, 120.0);
  EXPECT_NEAR(report.summary.coverage_m2, 3.9 * 3.9, 1.0);
}

TEST(Trial, ReturnsToTheStartWhenAsked) {
  // A 6 x 4 m box, the robot starting at its left end: it must drive right to see the far end, then back.
  const std::string yaml =
      "name: box\nfloor_surface: floor\nsurfaces: [{name: wall, shade: 0.8}, {name: floor, shade: 0.5}]\n"
      "walls:\n  - {from: [-3, -2], to: [3, -2]}\n  - {from: [3, -2], to: [3, 2]}\n  - {from: [3, 2], to: [-3, 2]}\n"
      "  - {from: [-3, 2], to: [-3, -2]}\nrooms: []\nspawn: [[-2.5, -1], [-1.5, -1], [-1.5, 1], [-2.5, 1], [-2.5, -1]]\n";
  explorer::TrialConfig config;
  config.duration_s = 600.0;
  config.exploration.return_to_start = true;
  const explorer::TrialReport report = run_blind(sim::parse_world(yaml, "box.yaml"), config);
  EXPECT_EQ(report.summary.end_reason, "explored");
  const robot::Pose2 start = report.summary.start_pose, end = report.path.back();
  EXPECT_LT(std::hypot(end.x_m - start.x_m, end.y_m - start.y_m), 0.2);
  EXPECT_GT(report.summary.path_length_m, 1.0) << "it went somewhere first";
}

TEST(Trial, StopRequestEndsItAsStopped) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimRobot robot(world, without_camera());
  explorer::Trial trial({}, robot, rooms_of(world));
  struct Stopper : explorer::TrialObserver {
    explorer::Trial* trial = nullptr;
    void on_event(const explorer::TrialEvent& e) override {
      if (e.t_s >= 3.0) trial->request_stop();
    }
  } stopper;
  stopper.trial = &trial;
  trial.add_observer(&stopper);
  const explorer::TrialReport report = trial.run();
  EXPECT_EQ(report.summary.end_reason, "stopped");
  EXPECT_NEAR(report.summary.sim_time_s, 3.1, 0.11);
}

TEST(Trial, AStopBeforeTheFirstTickEndsItStoppedWithAReportAndAMap) {
  // "A trial stopped at any tick ends stopped with its report, however empty" (it used to fail at tick 0
  // encoding the PNG of a map that had no cell yet).
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimRobot robot(world, without_camera());
  explorer::Trial trial({}, robot, rooms_of(world));
  trial.request_stop();
  const explorer::TrialReport report = trial.run();
  EXPECT_EQ(report.summary.end_reason, "stopped");
  EXPECT_EQ(report.summary.sim_time_s, 0.0);
  ASSERT_EQ(report.path.size(), 1u) << "tick 0's pose";
  const std::vector<unsigned char> png = explorer::render_map_png(report);
  ASSERT_GE(png.size(), 8u);
  EXPECT_EQ(std::vector<unsigned char>(png.begin(), png.begin() + 8), (std::vector<unsigned char>{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}));
  EXPECT_NO_THROW(explorer::to_json(report).dump());
}

TEST(TrialConfig, RefusesBadValuesByName) {
  explorer::TrialConfig config;
  config.duration_s = 0;
  EXPECT_THROW(explorer::validate(config), std::invalid_argument);
  config = {};
  config.memory.score_every_ticks = 0;
  EXPECT_THROW(explorer::validate(config), std::invalid_argument);
  config = {};
  config.curiosity.ssim_threshold = 1.5;
  EXPECT_THROW(explorer::validate(config), std::invalid_argument);
  config = {};
  config.exploration.planner_frequency = -1;
  EXPECT_THROW(explorer::validate(config), std::invalid_argument);
  EXPECT_EQ(explorer::condition_from_string("lstm-inference"), explorer::Condition::lstm_inference);
  EXPECT_FALSE(explorer::condition_from_string("random").has_value());
}

namespace {

explorer::ModelCheckpoint convlstm_checkpoint(std::uint64_t seed, const std::string& id) {
  memory::ConvLstmConfig c;
  c.layer_norm = false;
  return {id, "convlstm", memory::hyperparameters_json(c), memory::ConvLstmAutoencoder(c, seed).save_weights(), std::nullopt, {}};
}

using vemx::test::refusal;

}  // namespace

TEST(MemoryTrial, EachConditionTakesOnlyItsOwnKindOfModel) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimConfig sim_config;
  sim::SimRobot robot(world, sim_config);
  explorer::TrialConfig config;
  config.condition = explorer::Condition::vae;
  EXPECT_EQ(refusal([&] { explorer::Trial(config, robot, rooms_of(world)); }), "model: the vae condition needs a vae model");
  config.condition = explorer::Condition::lstm_inference;
  const explorer::ModelCheckpoint vae{"v",          "vae", memory::hyperparameters_json(memory::VaeConfig{}), memory::VaeBaseline().save_weights(),
                                      std::nullopt, {}};
  EXPECT_EQ(refusal([&] { explorer::Trial(config, robot, rooms_of(world), vae); }),
            "model: the lstm-inference condition needs a convlstm model, not a vae");
  config.condition = explorer::Condition::frontier;
  EXPECT_EQ(refusal([&] { explorer::Trial(config, robot, rooms_of(world), vae); }), "model: the frontier condition uses no model");
  explorer::Trial blind(config, robot, rooms_of(world));
  EXPECT_EQ(refusal([&] { blind.swap_model(vae); }), "model: the frontier condition has no model to swap");
}

TEST(MemoryTrial, ScoresEveryClipAttributesItAndRecordsAHotSwap) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimConfig sim_config;
  sim_config.seed = 2;
  sim::SimRobot robot(world, sim_config);
  explorer::TrialConfig config;
  config.condition = explorer::Condition::lstm_learning;
  config.duration_s = 6.0;
  config.memory.copy_every_frames = 20;
  config.memory.forgetting_clips = 2;
  const explorer::ModelCheckpoint first = convlstm_checkpoint(1, "first");
  const explorer::BaselineClips baseline = sim_host::baseline_clips(config, first);
  ASSERT_EQ(baseline.held_out.size(), 2u);
  EXPECT_TRUE(baseline.rehearsal.empty()) << "no rehearsal by default";
  explorer::TrialConfig too_many = config;
  too_many.memory.forgetting_clips = 3;
  EXPECT_EQ(refusal([&] { explorer::Trial(too_many, robot, rooms_of(world), first, baseline); }),
            "memory.forgetting_clips: 3 held-out clips asked for, the host gave 2");
  explorer::Trial trial(config, robot, rooms_of(world), first, baseline);
  struct Counter : explorer::TrialObserver {
    int ssim = 0, frames = 0, swaps = 0;
    void on_event(const explorer::TrialEvent& e) override {
      if (const auto* s = std::get_if<explorer::SsimEvent>(&e.body)) {
        ++ssim;
        EXPECT_EQ(s->frame_ssim.size(), 10u);
      }
      if (const auto* f = std::get_if<explorer::FramesEvent>(&e.body)) {
        ++frames;
        EXPECT_EQ(f->frame.size(), 64u * 64u);
      }
      swaps += std::holds_alternative<explorer::ModelSwapEvent>(e.body);
    }
  } counter;
  trial.add_observer(&counter);
  memory::ConvLstmConfig other;
  other.layer_norm = true;  // another architecture: refused at once
  const std::string refused = refusal([&] {
    trial.swap_model({"x", "convlstm", memory::hyperparameters_json(other), memory::ConvLstmAutoencoder(other).save_weights(), std::nullopt, {}});
  });
  EXPECT_EQ(refused.rfind("model: ", 0), 0u) << refused;
  trial.swap_model(convlstm_checkpoint(2, "second"));
  const explorer::TrialReport report = trial.run();
  EXPECT_EQ(counter.ssim, 26) << "ticks 10, 12, ..., 60: every memory.score_every_ticks = 2 (the default) once the first ten frames are in";
  EXPECT_EQ(report.summary.clips_skipped, 0) << "a lockstep robot waits for the model";
  EXPECT_EQ(counter.frames, counter.ssim);
  EXPECT_EQ(counter.swaps, 1);
  ASSERT_EQ(report.model_swaps.size(), 1u);
  EXPECT_EQ(report.model_swaps[0].tick, 0) << "applied at the next tick";
  EXPECT_EQ(report.model_swaps[0].model_id, "second");
  EXPECT_EQ(report.summary.model_id, "first");
  int with_ssim = 0;
  for (const auto& t : report.time_series) with_ssim += t.ssim.has_value();
  EXPECT_EQ(with_ssim, 6) << "the 1 Hz samples from t = 1 s on";
  // Forgetting is measured once at the start (no room was left in 6 s), with the weights the trial began
  // with: the swap lands at tick 0 before it, so the second checkpoint's, scored here independently.
  ASSERT_EQ(report.forgetting.size(), 1u);
  EXPECT_FALSE(report.forgetting[0].after_room.has_value());
  memory::ConvLstmConfig c;
  c.layer_norm = false;
  memory::ConvLstmAutoencoder second(c, 2);
  double expected = 0.0;
  for (const memory::Clip& clip : baseline.held_out) expected += memory::score_reconstruction(clip, second.reconstruct(clip), {}).ssim / 2.0;
  EXPECT_NEAR(report.forgetting[0].held_out_ssim, expected, 1e-9);
}

namespace {
/// The simulator as if it were a real robot at 20x real time: the same sensors, its clock said to be the
/// wall clock (so the trial does not wait for the model), each 0.1 s tick taking 5 ms of wall time, less than
/// a clip's scoring (12-25 ms here).
class WallClockSim final : public robot::Robot {
 public:
  explicit WallClockSim(sim::SimRobot& sim) : sim_(sim) {}
  robot::Observation observe() override { return sim_.observe(); }
  void command(const robot::Twist& t) override { sim_.command(t); }
  void advance(double period_s) override {
    std::this_thread::sleep_for(std::chrono::microseconds(std::lround(period_s / 20.0 * 1e6)));
    sim_.advance(period_s);
  }
  double now_s() const override { return sim_.now_s(); }
  robot::ClockMode clock_mode() const override { return robot::ClockMode::wall; }
  robot::MotionLimits limits() const override { return sim_.limits(); }

 private:
  sim::SimRobot& sim_;
};
}  // namespace

TEST(MemoryTrial, AWallClockRobotNeverWaitsForTheModelAndTheReportCountsTheClipsItSkipped) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimConfig sim_config;
  sim_config.seed = 2;
  sim::SimRobot sim(world, sim_config);
  WallClockSim robot(sim);
  explorer::TrialConfig config;
  config.condition = explorer::Condition::lstm_inference;
  config.duration_s = 6.0;
  config.memory.score_every_ticks = 1;  // a clip due on every tick from tick 9 on: 52 in all
  explorer::Trial trial(config, robot, rooms_of(world), convlstm_checkpoint(1, "first"));
  struct Counter : explorer::TrialObserver {
    int ssim = 0;
    void on_event(const explorer::TrialEvent& e) override { ssim += std::holds_alternative<explorer::SsimEvent>(e.body); }
  } counter;
  trial.add_observer(&counter);
  const explorer::TrialReport report = trial.run();
  EXPECT_GT(report.summary.clips_skipped, 0) << "a tick takes less than a clip's scoring";
  EXPECT_GT(counter.ssim, 0);
  // Each due clip was scored or skipped, but for the last ones handed over and not yet done at the end.
  EXPECT_LE(counter.ssim + report.summary.clips_skipped, 52);
  EXPECT_GE(counter.ssim + report.summary.clips_skipped, 50);
}

TEST(Trial, OnlyLstmLearningTakesBaselineClips) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimRobot robot(world, {});
  explorer::TrialConfig config;
  config.condition = explorer::Condition::lstm_inference;
  explorer::BaselineClips baseline;
  baseline.held_out.resize(1);
  EXPECT_EQ(refusal([&] { explorer::Trial(config, robot, rooms_of(world), convlstm_checkpoint(1, "m"), baseline); }),
            "baseline: only lstm-learning takes baseline clips");
  EXPECT_TRUE(sim_host::baseline_clips(config, convlstm_checkpoint(1, "m")).held_out.empty());
  config.condition = explorer::Condition::lstm_learning;
  config.memory.forgetting_clips = 1;
  baseline.held_out[0] = memory::Clip(3, memory::GreyImage{64, 64, std::vector<float>(64 * 64, 0.5f)});
  EXPECT_EQ(refusal([&] { explorer::Trial(config, robot, rooms_of(world), convlstm_checkpoint(1, "m"), baseline); }),
            "held-out clip: 3 frames, the model takes 10");
}

TEST(Exploration, AnInitialTurnLooksAroundBeforeTheFirstGoal) {
  const sim::World world = sim::load_world("eight_rooms");
  sim::SimRobot robot(world, without_camera(3));
  explorer::TrialConfig config;
  config.duration_s = 15.0;
  config.exploration.initial_turn = true;
  explorer::Trial trial(config, robot, rooms_of(world));
  struct Watch : explorer::TrialObserver {
    double turned = 0.0, last_yaw = 0.0, moved_before_goal = 0.0, first_goal_s = -1.0;
    bool started = false;
    robot::Pose2 start;
    void on_event(const explorer::TrialEvent& e) override {
      if (const auto* p = std::get_if<explorer::PoseEvent>(&e.body); p && first_goal_s < 0) {
        if (!started) start = p->pose, last_yaw = p->pose.yaw_rad, started = true;
        turned += std::abs(robot::normalize_angle(p->pose.yaw_rad - last_yaw));
        last_yaw = p->pose.yaw_rad;
        moved_before_goal = std::max(moved_before_goal, std::hypot(p->pose.x_m - start.x_m, p->pose.y_m - start.y_m));
      }
      if (std::holds_alternative<explorer::GoalEvent>(e.body) && first_goal_s < 0) first_goal_s = e.t_s;
    }
  } watch;
  trial.add_observer(&watch);
  trial.run();
  ASSERT_GT(watch.first_goal_s, 0.0);
  EXPECT_GT(watch.turned, 2 * M_PI - 0.2) << "a full turn first";
  EXPECT_LT(watch.moved_before_goal, 0.02) << "on the spot";
}

TEST(Attribution, EachFramesSsimGoesWhereTheCameraWasWhenItWasTaken) {
  const planner::OccupancyGrid grid(0.05, {-5.0, -5.0}, 200, 200, planner::OccupancyGrid::free);
  auto frontier_at = [&](double x, double y) {
    planner::Frontier f;
    for (int i = -3; i <= 3; ++i) f.cells.push_back(grid.cell_at({x + i * 0.05, y}));
    f.centroid = {x, y};
    return f;
  };
  planner::CuriosityConfig config;
  config.ssim_threshold = 0.85;  // explicit, so the expectations below do not follow the tuned defaults
  config.paper_gain = 100.0;
  config.view_range_m = 4.0;
  config.front_half_angle_rad = M_PI;  // both frontiers count, whichever way the robot faces
  config.place_statistic = planner::PlaceStatistic::lowest;
  // The clip's oldest frame looked east at something novel; the robot then turned north to a familiar view.
  std::deque<robot::Pose2> poses = {{0.0, 0.0, M_PI / 2}, {0.0, 0.0, 0.0}};
  for (int i = 0; i < 9; ++i) poses.push_back({0.0, 0.0, M_PI / 2});
  const std::vector<double> frames = {0.5, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95, 0.95};
  const double clip = 0.905;
  const auto east = frontier_at(3.0, 0.0), north = frontier_at(0.0, 3.0);
  const robot::Pose2 robot{0.0, 0.0, 0.0};

  planner::CuriosityField per_frame(config);
  explorer::attribute(per_frame, clip, frames, poses, grid, 1.0, true);
  EXPECT_DOUBLE_EQ(*per_frame.frontier_ssim(east, grid), 0.5);
  EXPECT_DOUBLE_EQ(*per_frame.frontier_ssim(north, grid), 0.95);
  EXPECT_NEAR(per_frame.bonus(east, grid, robot), 100.0 * (0.85 - 0.5), 1e-9);
  EXPECT_EQ(per_frame.bonus(north, grid, robot), 0.0);

  planner::CuriosityField per_clip(config);
  explorer::attribute(per_clip, clip, frames, poses, grid, 1.0, false);
  EXPECT_FALSE(per_clip.frontier_ssim(east, grid).has_value()) << "the novel view is lost";
  EXPECT_DOUBLE_EQ(*per_clip.frontier_ssim(north, grid), clip);

  EXPECT_THROW(explorer::attribute(per_clip, clip, frames, {}, grid, 1.0, true), std::invalid_argument);
}

TEST(Attribution, TheLaggedScoreGoesToThePoseOfTheFrameItReconstructs) {
  std::deque<robot::Pose2> window;  // 15 frames' camera poses, oldest first, frame i at x = i
  for (int i = 0; i < 15; ++i) window.push_back({double(i), 0.0, 0.0});
  memory::NoveltyScoreConfig score;  // the text's score: every frame, up to the newest
  EXPECT_EQ(explorer::scored_poses(window, score).size(), 15u);
  EXPECT_EQ(explorer::scored_poses(window, score).back().x_m, 14.0);
  score.kind = memory::ScoreKind::lagged;  // the code's: the pair ends 4 frames before the newest
  EXPECT_EQ(explorer::scored_poses(window, score).size(), 11u);
  EXPECT_EQ(explorer::scored_poses(window, score).back().x_m, 10.0);
  score.scored_frame = 0;
  EXPECT_EQ(explorer::scored_poses(window, score).back().x_m, 14.0);
  score.scored_frame = 15;
  EXPECT_THROW(explorer::scored_poses(window, score), std::invalid_argument);
}

TEST(AttributeByDirection, AnObjectOnTheCamerasLeftLowersThePlacesOnTheLeftOnly) {
  // The same view from the same pose, rendered without and with a crate ahead and to the left: the SSIM of
  // the two frames is low only down the columns the crate fills, and by direction it reaches the places on
  // the robot's left, not those on its right.
  const std::string crate = "objects:\n  - {kind: box, center: [0.6, 0.9], yaw_rad: 0, size_m: [0.5, 0.5, 0.6], surface: crate}";
  auto frame = [](const std::string& objects) {
    sim::SimConfig config;
    config.start_pose = {-1.0, 0.0, 0.0};  // facing +x: the crate is 0.9 m to the left, 1.6 m ahead
    sim::SimRobot robot(sim::parse_world(test::square_room_yaml(objects), "square.yaml"), config);
    return memory::to_grey(robot.observe().image);
  };
  const memory::GreyImage empty = frame("objects: []"), with_crate = frame(crate);
  const memory::SsimProfile profile = memory::ssim_profile(empty, with_crate);
  ASSERT_EQ(profile.columns.size(), 54u) << "64 columns less the 11x11 window's radius on each side";
  const auto half = profile.columns.begin() + 27;
  EXPECT_LT(*std::min_element(profile.columns.begin(), half), 0.7) << "the crate is on the image's left";
  EXPECT_GT(*std::min_element(half, profile.columns.end()), 0.99) << "the right half is the same room";

  planner::OccupancyGrid grid(0.05, {-2.0, -2.0}, 80, 80);
  std::fill(grid.cells.begin(), grid.cells.end(), planner::OccupancyGrid::free);
  planner::CuriosityConfig config;
  config.view_range_m = 1.5;
  const robot::Pose2 camera{-0.9, 0.0, 0.0};
  const std::vector<double> rays = explorer::ray_ssim(profile.columns, 64, config.hfov_rad, config.view_rays);
  ASSERT_EQ(rays.size(), std::size_t(config.view_rays));
  EXPECT_DOUBLE_EQ(rays.front(), profile.columns.back()) << "ray 0 looks along the view's right edge";
  EXPECT_DOUBLE_EQ(rays.back(), profile.columns.front()) << "the last ray along its left edge";
  planner::CuriosityField by_direction(config), whole_frame(config);
  explorer::attribute_by_direction(by_direction, {profile.columns}, 64, {camera}, grid, 1.0, true);
  explorer::attribute(whole_frame, profile.ssim, {profile.ssim}, {camera}, grid, 1.0, true);
  const robot::Point2 left{0.2, 0.5}, right{0.2, -0.5};  // 1.1 m ahead, 24 degrees either side
  EXPECT_LT(*by_direction.ssim_at(left), 0.7);
  EXPECT_GT(*by_direction.ssim_at(right), 0.99);
  EXPECT_DOUBLE_EQ(*whole_frame.ssim_at(left), profile.ssim);
  EXPECT_DOUBLE_EQ(*whole_frame.ssim_at(right), profile.ssim) << "without direction both sides get the frame's SSIM";
}

TEST(SimHost, OffersTheShippedWorldsAndBuildsEachTrialsRobot) {
  sim_host::SimHost host;
  EXPECT_EQ(host.info().kind, "sim");
  EXPECT_EQ(host.info().worlds, sim::shipped_world_names());
  EXPECT_EQ(host.info().capabilities, std::vector<std::string>{"sim"});
  EXPECT_EQ(host.info().clock, robot::ClockMode::lockstep);
  EXPECT_NO_THROW(host.check_world("eight_rooms"));
  try {
    host.check_world("atlantis");
    FAIL();
  } catch (const NotFound& e) {
    EXPECT_EQ(e.field(), "world");
    std::string known;  // the embedded list's, so that a world added to sim_backend/worlds/ is named too
    for (const std::string& name : sim::shipped_world_names()) known += (known.empty() ? "" : ", ") + name;
    EXPECT_EQ(std::string(e.what()), "world: no world 'atlantis' (known: " + known + ")");
  }

  explorer::TrialConfig config;
  config.world = "eight_rooms";
  config.seed = 4;
  explorer::HostedTrial blind = host.open(config, std::nullopt);
  EXPECT_EQ(blind.world, "eight_rooms");
  ASSERT_NE(blind.robot, nullptr);
  EXPECT_TRUE(blind.robot->observe().image.pixels.empty()) << "frontier's robot is blind";
  EXPECT_EQ(blind.rooms.size(), 8u);
  EXPECT_TRUE(blind.baseline.held_out.empty());
  // The same seed, the same start pose as a simulator built by hand.
  sim::SimConfig by_hand;
  by_hand.seed = 4;
  by_hand.camera.enabled = false;
  EXPECT_EQ(blind.robot->observe().odom_pose.x_m, sim::SimRobot(sim::load_world("eight_rooms"), by_hand).observe().odom_pose.x_m);

  config.condition = explorer::Condition::lstm_learning;
  config.memory.forgetting_clips = 2;
  explorer::HostedTrial seeing = host.open(config, convlstm_checkpoint(1, "m"));
  const robot::Image image = seeing.robot->observe().image;
  EXPECT_EQ(image.width, 64);
  EXPECT_EQ(image.height, 64);
  EXPECT_EQ(seeing.baseline.held_out.size(), 2u);
  EXPECT_TRUE(seeing.baseline.rehearsal.empty());
}

TEST(SimHost, ReadsWorldFilesOnlyWhenAllowed) {
  const auto file = std::filesystem::temp_directory_path() / "vemx_sim_host_square_room.yaml";
  std::ofstream(file) << test::square_room_yaml();
  sim_host::SimHost server_host;
  EXPECT_THROW(server_host.check_world(file.string()), NotFound) << "a server must not read a client's files";
  sim_host::SimHost tool_host({.allow_world_files = true});
  explorer::TrialConfig config;
  config.world = file.string();
  EXPECT_EQ(tool_host.open(config, std::nullopt).world, "square_room");
  config.world = (std::filesystem::temp_directory_path() / "vemx_no_such_world.yaml").string();
  EXPECT_THROW(tool_host.open(config, std::nullopt), sim::WorldError);
  std::filesystem::remove(file);
}

TEST(MemoryTrial, TheCuriosityThresholdIsTheCheckpointsOwnUnlessOneIsAskedFor) {
  const sim::World world = sim::load_world("eight_rooms");
  auto threshold_used = [&](const explorer::TrialConfig& config, std::optional<double> checkpoints_own) {
    sim::SimConfig sim_config;
    sim_config.camera.width = sim_config.camera.height = 64;
    sim::SimRobot robot(world, sim_config);
    explorer::ModelCheckpoint model = convlstm_checkpoint(3, "m");
    model.novelty_threshold = checkpoints_own;
    explorer::Trial trial(config, robot, rooms_of(world), model);
    return trial.run().settings.at("curiosity.ssim_threshold");
  };
  explorer::TrialConfig config;
  config.condition = explorer::Condition::lstm_inference;
  config.duration_s = 0.2;
  EXPECT_EQ(threshold_used(config, 0.875), "0.875") << "the checkpoint's own";
  EXPECT_EQ(threshold_used(config, std::nullopt), "0.92") << "a checkpoint without one: curiosity.ssim_threshold";
  config.curiosity.ssim_threshold = 0.8;
  EXPECT_EQ(threshold_used(config, 0.875), "0.875") << "memory.checkpoint_threshold still on";
  config.memory.checkpoint_threshold = false;
  EXPECT_EQ(threshold_used(config, 0.875), "0.8");
}
