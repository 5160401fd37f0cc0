#include "vemx/explorer/trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <stdexcept>

#include "async_scorer.hpp"
#include "vemx/common/conditions.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/explorer/settings.hpp"
#include "vemx/explorer/trial_request.hpp"

namespace vemx::explorer {

namespace {

// Condition's values are kConditionSpecs' indices (common/conditions.hpp), in its order.
static_assert(kConditionSpecs.size() == 4 && kConditionSpecs[int(Condition::lstm_learning)].learning &&
              kConditionSpecs[int(Condition::vae)].architecture == "vae" && kConditionSpecs[int(Condition::frontier)].architecture.empty());
const ConditionSpec& spec_of(Condition condition) { return kConditionSpecs[std::size_t(condition)]; }

}  // namespace

const char* to_string(Condition condition) { return spec_of(condition).name.data(); }  // the names are literals

std::optional<Condition> condition_from_string(const std::string& name) {
  const ConditionSpec* spec = find_condition(name);
  if (!spec) return std::nullopt;
  return Condition(spec - kConditionSpecs.data());
}

void validate(const TrialConfig& c) {
  require(c.duration_s > 0 && std::isfinite(c.duration_s), "duration_s", "must be a positive number of seconds");
  fields::check(c);  // every setting's range, from TrialConfig::fields() and its sections'
  // The cross-field rules.
  require(c.time_series_hz <= c.tick_hz, "time_series_hz", "must be in (0, tick_hz]");
  planner::validate(c.exploration);  // the planner's own (band, clamp, inflation radius)
}

std::string architecture_for(Condition condition) { return std::string(spec_of(condition).architecture); }

Trial::Trial(TrialConfig config, robot::Robot& robot, std::vector<RoomInfo> rooms, std::optional<ModelCheckpoint> model, BaselineClips baseline)
    : config_((validate(config), std::move(config))),
      robot_(robot),
      rooms_(std::move(rooms)),
      controller_(config_.exploration, robot.limits(), robot.navigator() ? planner::GoalDriver::navigator : planner::GoalDriver::follower) {
  const bool learning = config_.condition == Condition::lstm_learning;
  if (!learning) require(baseline.held_out.empty() && baseline.rehearsal.empty(), "baseline", "only lstm-learning takes baseline clips");
  const std::string architecture = model_architecture(config_, model.has_value());
  if (architecture.empty()) return;
  require(model.has_value(), "model", std::string("the ") + to_string(config_.condition) + " condition needs a " + architecture + " model");
  check_architecture(config_, *model);
  memory_ = std::make_unique<VisualMemory>(*model, learning, config_.memory);
  if (learning) {
    const std::size_t held_out = std::size_t(config_.memory.forgetting_clips), rehearsal = std::size_t(config_.memory.rehearsal_clips);
    require(baseline.held_out.size() >= held_out, "memory.forgetting_clips",
            std::to_string(held_out) + " held-out clips asked for, the host gave " + std::to_string(baseline.held_out.size()));
    require(baseline.rehearsal.size() >= rehearsal, "memory.rehearsal_clips",
            std::to_string(rehearsal) + " rehearsal clips asked for, the host gave " + std::to_string(baseline.rehearsal.size()));
    baseline.held_out.resize(held_out);
    baseline.rehearsal.resize(rehearsal);
    held_out_ = std::move(baseline.held_out);
    memory_->set_rehearsal_clips(std::move(baseline.rehearsal));
    if (!held_out_.empty()) memory_->learner_ssim(held_out_);  // refuses clips that do not fit the model now, not mid-trial
  }
  if (config_.memory.checkpoint_threshold && model->novelty_threshold) config_.curiosity.ssim_threshold = *model->novelty_threshold;
  curiosity_ = std::make_unique<planner::CuriosityField>(config_.curiosity);
  controller_.set_bonus(curiosity_.get());
}

Trial::~Trial() = default;

void Trial::swap_model(ModelCheckpoint checkpoint) {
  require(memory_ != nullptr, "model", std::string("the ") + to_string(config_.condition) + " condition has no model to swap");
  memory_->check(checkpoint);
  std::lock_guard lock(swap_mutex_);
  pending_swap_ = std::move(checkpoint);
}

namespace {
std::vector<std::uint8_t> to_bytes(const memory::GreyImage& image) {
  std::vector<std::uint8_t> out(image.pixels.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = std::uint8_t(std::lround(std::clamp(image.pixels[i], 0.0f, 1.0f) * 255.0f));
  return out;
}

struct Samples {
  std::vector<double> values;
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return s / double(values.size());
  }
  double stddev() const {
    if (values.size() < 2) return 0.0;
    const double m = mean();
    double s = 0;
    for (double v : values) s += (v - m) * (v - m);
    return std::sqrt(s / double(values.size() - 1));
  }
};
/// Whether a clip of `frames` goes to the curiosity field frame by frame (each to its own camera pose, the last
/// `frames` of `camera_poses`): asked for, and every frame's pose known. Otherwise the clip goes to the newest.
bool frame_by_frame(std::size_t frames, const std::deque<robot::Pose2>& camera_poses, bool each_frame) {
  if (camera_poses.empty()) throw std::invalid_argument("camera_poses: none to attribute to");
  return each_frame && frames <= camera_poses.size();
}

}  // namespace

void attribute(planner::CuriosityField& field, double clip_ssim, const std::vector<double>& frame_ssim, const std::deque<robot::Pose2>& camera_poses,
               const planner::OccupancyGrid& walls, double t_s, bool each_frame) {
  const std::size_t frames = frame_ssim.size();
  if (frame_by_frame(frames, camera_poses, each_frame)) {
    for (std::size_t i = 0; i < frames; ++i) field.record(frame_ssim[i], camera_poses[camera_poses.size() - frames + i], walls, t_s);
  } else {
    field.record(clip_ssim, camera_poses.back(), walls, t_s);
  }
}

std::deque<robot::Pose2> scored_poses(const std::deque<robot::Pose2>& window_poses, const memory::NoveltyScoreConfig& score) {
  const std::size_t newer = score.kind == memory::ScoreKind::lagged ? std::size_t(score.scored_frame) : 0;
  if (newer >= window_poses.size()) throw std::invalid_argument("window_poses: none up to the scored frame");
  return {window_poses.begin(), window_poses.end() - std::ptrdiff_t(newer)};
}

std::vector<double> ray_ssim(const std::vector<double>& columns, int image_width, double hfov_rad, int rays) {
  if (columns.empty() || int(columns.size()) > image_width) throw std::invalid_argument("columns: none, or more than the image is wide");
  const int first_column = (image_width - int(columns.size())) / 2;  // the SSIM window's radius
  const double focal_px = 0.5 * image_width / std::tan(0.5 * hfov_rad);
  std::vector<double> out;
  for (int r = 0; r < rays; ++r) {
    const double off_heading = rays == 1 ? 0.0 : hfov_rad * (double(r) / (rays - 1) - 0.5);  // left of the heading: positive
    const double u = 0.5 * image_width - focal_px * std::tan(off_heading);                   // pixel columns count from the left
    const int column = std::clamp(int(std::floor(u)) - first_column, 0, int(columns.size()) - 1);
    out.push_back(columns[std::size_t(column)]);
  }
  return out;
}

void attribute_by_direction(planner::CuriosityField& field, const std::vector<std::vector<double>>& frame_columns, int image_width,
                            const std::deque<robot::Pose2>& camera_poses, const planner::OccupancyGrid& walls, double t_s, bool each_frame) {
  if (frame_columns.empty()) throw std::invalid_argument("frame_columns: no frames");
  const double hfov = field.config().hfov_rad;
  const int rays = field.config().view_rays;
  const std::size_t frames = frame_columns.size();
  if (frame_by_frame(frames, camera_poses, each_frame)) {
    for (std::size_t i = 0; i < frames; ++i)
      field.record(ray_ssim(frame_columns[i], image_width, hfov, rays), camera_poses[camera_poses.size() - frames + i], walls, t_s);
    return;
  }
  std::vector<double> mean(frame_columns.front().size(), 0.0);
  for (const std::vector<double>& columns : frame_columns) {
    if (columns.size() != mean.size()) throw std::invalid_argument("frame_columns: frames of different widths");
    for (std::size_t c = 0; c < mean.size(); ++c) mean[c] += columns[c] / double(frames);
  }
  field.record(ray_ssim(mean, image_width, hfov, rays), camera_poses.back(), walls, t_s);
}

void Trial::emit(int tick, double t_s, decltype(TrialEvent::body) body) {
  const TrialEvent event{tick, t_s, std::move(body)};
  for (TrialObserver* o : observers_) o->on_event(event);
}

/// What one run() carries from tick to tick.
struct Trial::Run {
  Run(const TrialConfig& config, const std::vector<RoomInfo>& rooms)
      : wall_start(std::chrono::steady_clock::now()),
        period(1.0 / config.tick_hz),
        ticks(int(std::lround(config.duration_s * config.tick_hz))),
        sample_every(std::max(1, int(std::lround(config.tick_hz / config.time_series_hz)))),
        tracker(rooms, config.room_rule) {}

  const std::chrono::steady_clock::time_point wall_start;
  const double period;     ///< s of robot time per tick
  const int ticks;         ///< the time limit, in ticks
  const int sample_every;  ///< ticks between time-series samples
  TrialReport report;
  RoomTracker tracker;
  std::optional<double> last_ssim;
  std::map<std::string, Samples> room_ssim;
  std::deque<robot::Pose2> camera_poses;  ///< the camera's pose at each of the latest frames, oldest first
  std::string end_reason = "time_limit";
  double coverage = 0.0, path_length = 0.0;
  std::uint32_t bumps = 0;
  double t0 = 0.0;  ///< the robot clock at the start
  // The current tick.
  int tick = 0;
  robot::Observation obs;
  double t = 0.0;   ///< robot time since the start
  double dt = 0.0;  ///< robot time since the last tick
  std::int64_t samples_taken = 0;
  // A navigator's goal.
  std::optional<std::uint64_t> sent_goal;  ///< the number of the goal sent last, until it is cancelled
  bool sent_goal_over = false;             ///< the navigator has reported it over (and the controller was told)
  std::optional<double> paused_since;      ///< robot time the current pause began
};

TrialReport Trial::run() {
  Run run(config_, rooms_);
  // A wall-clock robot never waits for the model: it scores on a thread of its own.
  if (memory_ && robot_.clock_mode() == robot::ClockMode::wall) scorer_ = std::make_unique<AsyncScorer>(*memory_);
  start_report(run);
  run.t0 = robot_.now_s();
  for (;; ++run.tick) {
    run.obs = robot_.observe();
    const double t = run.obs.stamp_s - run.t0;
    // A lockstep robot's ticks are a period apart exactly (its stamps carry rounding); a wall-clock robot's as its clock says.
    run.dt = run.tick == 0 ? 0.0 : robot_.clock_mode() == robot::ClockMode::lockstep ? run.period : t - run.t;
    run.t = t;
    for (TrialObserver* o : observers_) o->on_observation(run.tick, run.t, run.obs);
    apply_pending_swap(run);
    if (run.tick == 0) record_start(run);
    record_pose(run);
    score_memory(run);
    commit_learner(run, false);
    track_rooms(run);
    sample_time_series(run);
    if (should_stop(run)) break;
    if (!control(run)) break;
    robot_.advance(run.period);
  }
  stop_robot(run);
  scorer_.reset();  // a clip still being scored is not waited for by the robot, only by the report
  commit_learner(run, true);
  finish_report(run);
  return std::move(run.report);
}

void Trial::start_report(Run& run) {
  TrialSummary& s = run.report.summary;
  s.condition = to_string(config_.condition);
  s.world = config_.world;
  s.seed = config_.seed;
  run.report.room_layout = rooms_;
  if (memory_) s.model_id = memory_->model_id();
  for (const SettingInfo& setting : trial_settings()) run.report.settings[setting.name] = setting_value(config_, setting.name);
}

void Trial::apply_pending_swap(Run& run) {
  if (!memory_) return;
  std::optional<ModelCheckpoint> swap;
  {
    std::lock_guard lock(swap_mutex_);
    swap.swap(pending_swap_);
  }
  if (!swap) return;
  if (scorer_) scorer_->wait_idle();
  memory_->load(*swap);  // checked when it was asked for
  if (config_.memory.checkpoint_threshold && swap->novelty_threshold) curiosity_->set_ssim_threshold(*swap->novelty_threshold);
  run.report.model_swaps.push_back({run.t, run.tick, swap->id});
  emit(run.tick, run.t, ModelSwapEvent{swap->id});
}

void Trial::record_start(Run& run) {
  run.report.summary.start_pose = run.obs.odom_pose;
  measure_forgetting(run, std::nullopt);
}

void Trial::record_pose(Run& run) {
  const robot::Observation& obs = run.obs;
  if (!run.report.path.empty()) {
    const robot::Pose2& last = run.report.path.back();
    run.path_length += std::hypot(obs.odom_pose.x_m - last.x_m, obs.odom_pose.y_m - last.y_m);
  }
  run.report.path.push_back(obs.odom_pose);
  emit(run.tick, run.t, PoseEvent{obs.odom_pose, obs.twist});
  if (obs.bumps > run.bumps) {
    run.bumps = obs.bumps;
    emit(run.tick, run.t, BumpEvent{run.bumps});
  }
}

void Trial::score_memory(Run& run) {
  if (!memory_) return;
  if (scorer_)  // a clip handed over on an earlier tick has been scored
    if (std::optional<AsyncScorer::Result> done = scorer_->take()) use_score(run, done->score, done->camera_poses);
  const robot::Observation& obs = run.obs;
  if (obs.image.pixels.empty()) return;
  run.camera_poses.push_back({obs.odom_pose.x_m + config_.camera_forward_m * std::cos(obs.odom_pose.yaw_rad),
                              obs.odom_pose.y_m + config_.camera_forward_m * std::sin(obs.odom_pose.yaw_rad), obs.odom_pose.yaw_rad});
  if (run.camera_poses.size() > std::size_t(memory_->window_frames())) run.camera_poses.pop_front();  // one per frame of a window
  std::optional<memory::Clip> clip = memory_->push(obs.image, run.tick);
  if (!clip) return;
  if (!scorer_) return use_score(run, memory_->score(*clip), run.camera_poses);
  if (!scorer_->submit({std::move(*clip), run.camera_poses})) ++run.report.summary.clips_skipped;  // the model is still busy
}

void Trial::use_score(Run& run, const MemoryScore& score, const std::deque<robot::Pose2>& window_poses) {
  run.last_ssim = score.ssim;
  const std::deque<robot::Pose2> camera_poses = scored_poses(window_poses, config_.memory.score);
  if (config_.attribute_by_direction)
    attribute_by_direction(*curiosity_, score.frame_columns, score.frame.width, camera_poses, controller_.map_grid(), run.t,
                           config_.attribute_each_frame);
  else
    attribute(*curiosity_, score.ssim, score.frame_ssim, camera_poses, controller_.map_grid(), run.t, config_.attribute_each_frame);
  if (const RoomInfo* room = run.tracker.current()) run.room_ssim[room->id].values.push_back(score.ssim);
  emit(run.tick, run.t, SsimEvent{score.ssim, score.frame_ssim});
  emit(run.tick, run.t, FramesEvent{score.frame.width, score.frame.height, to_bytes(score.frame), to_bytes(score.reconstruction)});
}

void Trial::track_rooms(Run& run) {
  const RoomTracker::Change change = run.tracker.update(run.t, run.dt, {run.obs.odom_pose.x_m, run.obs.odom_pose.y_m});
  auto room_event = [&](RoomEvent::What what, const std::string& id) {
    const RoomInfo* room = nullptr;
    for (const RoomInfo& r : rooms_)
      if (r.id == id) room = &r;
    emit(run.tick, run.t, RoomEvent{what, id, room ? room->kind : "", room && room->anomalous});
  };
  if (change.left) {
    room_event(RoomEvent::What::left, *change.left);
    measure_forgetting(run, change.left);
  }
  if (change.entered) room_event(RoomEvent::What::entered, *change.entered);
  if (change.explored) room_event(RoomEvent::What::explored, *change.explored);
}

void Trial::sample_time_series(Run& run) {
  // Due from a quarter tick before each sample time: a lockstep robot's ticks land on it (its stamps carry
  // rounding), a wall-clock robot's come with its sensors, and a sample is taken at the first tick due.
  const double interval = run.period * run.sample_every, slack = 0.25 * run.period;
  if (run.t < double(run.samples_taken) * interval - slack) return;
  run.samples_taken = std::max(run.samples_taken + 1, std::int64_t(std::floor((run.t + slack) / interval)) + 1);
  const robot::Pose2& pose = run.obs.odom_pose;
  const RoomInfo* room = run.tracker.current();
  run.report.time_series.push_back(
      {run.t, pose.x_m, pose.y_m, pose.yaw_rad, run.coverage, room ? std::optional<std::string>(room->id) : std::nullopt, run.last_ssim});
}

bool Trial::should_stop(Run& run) {
  // A lockstep robot's time is the tick count; a wall-clock robot's ticks follow its sensors and clock.
  if (robot_.clock_mode() == robot::ClockMode::lockstep ? run.tick >= run.ticks : run.t >= config_.duration_s) return true;  // time_limit
  if (const std::optional<std::string> fault = robot_.fault()) {
    run.end_reason = *fault;  // sensor_timeout, clock_jumped_back: the robot has stopped itself
    return true;
  }
  if (const StopReason why = stop_requested_.load(); why != StopReason::none) {
    run.end_reason = why == StopReason::interrupted ? "interrupted" : "stopped";
    return true;
  }
  return false;
}

void Trial::stop_robot(Run& run) {
  if (robot::Navigator* navigator = robot_.navigator()) {
    if (run.sent_goal && !run.sent_goal_over) navigator->cancel_goal();
    run.sent_goal.reset();
  } else {
    robot_.command({});
  }
}

bool Trial::hold_while_paused(Run& run) {
  const bool paused = robot_.paused();
  if (paused && !run.paused_since) {
    run.paused_since = run.t;
    stop_robot(run);
  } else if (!paused && run.paused_since) {
    run.report.navigation.pauses.push_back({*run.paused_since, run.t});
    run.paused_since.reset();
    controller_.resume(run.obs);
  }
  return paused;
}

void Trial::drive_navigator(Run& run, robot::Navigator& navigator, const planner::ExplorationStep& step) {
  const std::optional<planner::Point2> goal = exploration_over() ? std::nullopt : controller_.goal();
  if (!goal) return stop_robot(run);
  if (run.sent_goal && !run.sent_goal_over && !step.goal_changed) return;
  // Facing the way the path arrives (explore_lite sends yaw 0, and Nav2 then turns on the spot at the goal).
  const planner::Path& path = controller_.path();
  const planner::Point2 from =
      path.points.size() >= 2 ? path.points[path.points.size() - 2] : planner::Point2{run.obs.odom_pose.x_m, run.obs.odom_pose.y_m};
  run.sent_goal = navigator.send_goal({goal->x, goal->y, std::atan2(goal->y - from.y, goal->x - from.x)});
  run.sent_goal_over = false;
}

bool Trial::control(Run& run) {
  if (hold_while_paused(run)) return true;
  robot::Navigator* navigator = robot_.navigator();
  if (navigator && run.sent_goal && !run.sent_goal_over) {
    const robot::GoalProgress progress = navigator->progress();
    if (progress.goal == *run.sent_goal) {
      controller_.on_navigation(progress);
      run.sent_goal_over = robot::is_final(progress.state);
    }
  }
  // A wall-clock robot moves while we think: its command goes out first, the scan is mapped and the plan
  // redone after. A navigator drives on its own: its goal follows the plan.
  const bool steer_first = robot_.clock_mode() == robot::ClockMode::wall && !navigator;
  planner::ExplorationStep step = steer_first ? controller_.steer(run.obs) : controller_.update(run.obs);
  if (navigator)
    drive_navigator(run, *navigator, step);
  else if (!exploration_over())
    robot_.command(step.command);
  if (steer_first) controller_.plan(run.obs, step);
  if (step.replanned) {
    run.coverage = controller_.grid().free_area_m2();
    emit(run.tick, run.t, CoverageEvent{run.coverage});
    FrontiersEvent frontiers;
    for (const auto& f : controller_.frontiers()) {
      frontiers.centroids.push_back(f.centroid);
      frontiers.costs.push_back(f.cost);
    }
    emit(run.tick, run.t, std::move(frontiers));
  }
  if (step.goal_changed && controller_.goal()) {
    emit(run.tick, run.t,
         GoalEvent{*controller_.goal(), controller_.frontiers().empty() ? 0.0 : controller_.frontiers().front().cost,
                   int(controller_.frontiers().size())});
  }
  if (!exploration_over()) return true;
  run.end_reason = controller_.status() == planner::ExplorationStatus::finished ? "explored" : "stuck";
  return false;
}

bool Trial::exploration_over() const {
  const planner::ExplorationStatus status = controller_.status();
  return status == planner::ExplorationStatus::finished || status == planner::ExplorationStatus::stuck;
}

void Trial::finish_report(Run& run) {
  TrialReport& report = run.report;
  report.final_map = controller_.map_grid();
  TrialSummary& s = report.summary;
  s.sim_time_s = run.obs.stamp_s - run.t0;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run.wall_start).count();
  s.path_length_m = run.path_length;
  s.coverage_m2 = report.final_map.free_area_m2();
  s.bumps = run.bumps;
  s.rooms_explored = run.tracker.explored_count();
  s.anomaly_rooms_explored = run.tracker.anomalous_explored_count();
  s.end_reason = run.end_reason;
  report.robot = robot_.describe();
  report.rooms_source = rooms_source_;
  if (const robot::Navigator* navigator = robot_.navigator()) {
    report.navigation.drive = "navigator";
    report.navigation.counts = navigator->counts();
  }
  if (run.paused_since) report.navigation.pauses.push_back({*run.paused_since, s.sim_time_s});
  for (const RoomVisit& v : run.tracker.visits()) {
    RoomRecord r{v.id, v.kind, v.anomalous, v.explored_s.has_value(), v.entered_s, v.explored_s, v.time_inside_s, 0, std::nullopt, std::nullopt};
    if (const auto it = run.room_ssim.find(v.id); it != run.room_ssim.end() && !it->second.values.empty()) {
      r.ssim_samples = int(it->second.values.size());
      r.ssim_mean = it->second.mean();
      r.ssim_std = it->second.stddev();
    }
    report.rooms.push_back(std::move(r));
  }
  emit(run.tick, s.sim_time_s, EndEvent{run.end_reason});
}

void Trial::set_learner_sink(LearnerSink sink) {
  if (config_.condition != Condition::lstm_learning) throw std::logic_error("set_learner_sink: only an lstm-learning trial learns");
  learner_sink_ = std::move(sink);
}

void Trial::commit_learner(Run& run, bool final) {
  if (!learner_sink_) return;
  const std::uint64_t steps = memory_->learning_steps();
  if (final ? steps == committed_steps_ : steps < committed_steps_ + std::uint64_t(config_.memory.commit_every_steps)) return;
  if (scorer_) scorer_->wait_idle();  // the learner learns on the scorer's thread
  LearnerCommit commit{memory_->learner_weights(), memory_->learning_steps(), run.t, run.tick, final};
  committed_steps_ = commit.steps;
  learner_sink_(commit);
}

void Trial::measure_forgetting(Run& run, const std::optional<std::string>& after_room) {
  if (held_out_.empty()) return;
  if (scorer_) scorer_->wait_idle();
  ForgettingSample f{run.t, run.tick, after_room, "", false, memory_->learner_ssim(held_out_)};
  for (const RoomInfo& r : rooms_)
    if (after_room && r.id == *after_room) {
      f.kind = r.kind;
      f.anomalous = r.anomalous;
    }
  run.report.forgetting.push_back(std::move(f));
}

}  // namespace vemx::explorer
