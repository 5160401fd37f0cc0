#include "vemx/explorer/trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <stdexcept>

#include "vemx/explorer/settings.hpp"

namespace vemx::explorer {

namespace {

constexpr std::size_t kMaxClipFrames = 1000;  // the longest clip a model may take (ConvLstmConfig::frames)

struct ConditionName {
  Condition condition;
  const char* name;
};
constexpr ConditionName kConditions[] = {
    {Condition::frontier, "frontier"},
    {Condition::vae, "vae"},
    {Condition::lstm_inference, "lstm-inference"},
    {Condition::lstm_learning, "lstm-learning"},
};

void require(bool ok, const char* field, const std::string& reason) {
  if (!ok) throw std::invalid_argument(std::string(field) + ": " + reason);
}

}  // namespace

const char* to_string(Condition condition) {
  for (const auto& c : kConditions)
    if (c.condition == condition) return c.name;
  return "frontier";
}

std::optional<Condition> condition_from_string(const std::string& name) {
  for (const auto& c : kConditions)
    if (name == c.name) return c.condition;
  return std::nullopt;
}

void validate(const TrialConfig& c) {
  require(c.duration_s > 0 && std::isfinite(c.duration_s), "duration_s", "must be a positive number of seconds");
  fields::check(c);  // every setting's range, from TrialConfig::fields() and its sections'
  // The cross-field rules.
  require(c.time_series_hz <= c.tick_hz, "time_series_hz", "must be in (0, tick_hz]");
  planner::validate(c.exploration);  // the planner's own (band, clamp, inflation radius)
}

std::string architecture_for(Condition condition) {
  switch (condition) {
    case Condition::frontier: return "";
    case Condition::vae: return "vae";
    case Condition::lstm_inference:
    case Condition::lstm_learning: return "convlstm";
  }
  return "";
}

Trial::Trial(TrialConfig config, robot::Robot& robot, std::vector<RoomInfo> rooms, std::optional<ModelCheckpoint> model, BaselineClips baseline)
    : config_((validate(config), std::move(config))),
      robot_(robot),
      rooms_(std::move(rooms)),
      controller_(config_.exploration, robot.limits()) {
  const std::string architecture = architecture_for(config_.condition);
  const bool learning = config_.condition == Condition::lstm_learning;
  if (!learning) require(baseline.held_out.empty() && baseline.rehearsal.empty(), "baseline", "only lstm-learning takes baseline clips");
  if (architecture.empty()) {
    require(!model, "model", "the frontier condition uses no model");
    return;
  }
  require(model.has_value(), "model", std::string("the ") + to_string(config_.condition) + " condition needs a " + architecture + " checkpoint");
  require(model->architecture == architecture, "model",
          std::string("the ") + to_string(config_.condition) + " condition needs a " + architecture + " checkpoint, not a " + model->architecture);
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
  curiosity_ = std::make_unique<planner::CuriosityField>(config_.curiosity, robot.limits());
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
}  // namespace

void attribute(planner::CuriosityField& field, double clip_ssim, const std::vector<double>& frame_ssim, const std::deque<robot::Pose2>& camera_poses,
               const planner::OccupancyGrid& walls, double t_s, bool each_frame) {
  if (camera_poses.empty()) throw std::invalid_argument("camera_poses: none to attribute to");
  const std::size_t frames = frame_ssim.size();
  if (each_frame && frames <= camera_poses.size()) {
    for (std::size_t i = 0; i < frames; ++i) field.record(frame_ssim[i], camera_poses[camera_poses.size() - frames + i], walls, t_s);
  } else {
    field.record(clip_ssim, camera_poses.back(), walls, t_s);
  }
}

void Trial::emit(int tick, double t_s, decltype(TrialEvent::body) body) {
  const TrialEvent event{tick, t_s, std::move(body)};
  for (TrialObserver* o : observers_) o->on_event(event);
}

TrialReport Trial::run() {
  const auto wall_start = std::chrono::steady_clock::now();
  const double period = 1.0 / config_.tick_hz;
  const int ticks = int(std::lround(config_.duration_s * config_.tick_hz));
  const int sample_every = std::max(1, int(std::lround(config_.tick_hz / config_.time_series_hz)));

  TrialReport report;
  report.summary.condition = to_string(config_.condition);
  report.summary.world = config_.world;
  report.summary.seed = config_.seed;
  report.room_layout = rooms_;
  if (memory_) report.summary.model_id = memory_->model_id();
  for (const SettingInfo& s : trial_settings()) report.settings[s.name] = setting_value(config_, s.name);
  RoomTracker tracker(rooms_, config_.room_rule);
  std::optional<double> last_ssim;
  std::map<std::string, Samples> room_ssim;
  std::deque<robot::Pose2> camera_poses;  // the camera's pose at each of the latest frames, oldest first
  auto measure_forgetting = [&](double t, int at_tick, const std::optional<std::string>& after_room) {
    if (held_out_.empty()) return;
    ForgettingSample f{t, at_tick, after_room, "", false, memory_->learner_ssim(held_out_)};
    for (const RoomInfo& r : rooms_)
      if (after_room && r.id == *after_room) {
        f.kind = r.kind;
        f.anomalous = r.anomalous;
      }
    report.forgetting.push_back(std::move(f));
  };

  std::string end_reason = "time_limit";
  double coverage = 0.0, path_length = 0.0;
  std::uint32_t bumps = 0;
  robot::Observation obs;
  int tick = 0;
  const double t0 = robot_.now_s();
  for (;; ++tick) {
    obs = robot_.observe();
    const double t = obs.stamp_s - t0;
    if (memory_) {
      std::optional<ModelCheckpoint> swap;
      {
        std::lock_guard lock(swap_mutex_);
        swap.swap(pending_swap_);
      }
      if (swap) {
        memory_->load(*swap);  // checked when it was asked for
        report.model_swaps.push_back({t, tick, swap->id});
        emit(tick, t, ModelSwapEvent{swap->id});
      }
    }
    if (tick == 0) {
      report.summary.start_pose = obs.odom_pose;
      measure_forgetting(t, tick, std::nullopt);
    }
    if (!report.path.empty()) {
      const robot::Pose2& last = report.path.back();
      path_length += std::hypot(obs.odom_pose.x_m - last.x_m, obs.odom_pose.y_m - last.y_m);
    }
    report.path.push_back(obs.odom_pose);
    emit(tick, t, PoseEvent{obs.odom_pose, obs.twist});
    if (obs.bumps > bumps) {
      bumps = obs.bumps;
      emit(tick, t, BumpEvent{bumps});
    }

    if (memory_ && !obs.image.pixels.empty()) {
      camera_poses.push_back({obs.odom_pose.x_m + config_.camera_forward_m * std::cos(obs.odom_pose.yaw_rad),
                              obs.odom_pose.y_m + config_.camera_forward_m * std::sin(obs.odom_pose.yaw_rad), obs.odom_pose.yaw_rad});
      if (camera_poses.size() > kMaxClipFrames) camera_poses.pop_front();
      if (std::optional<MemoryScore> score = memory_->observe(obs.image, tick)) {
        last_ssim = score->ssim;
        attribute(*curiosity_, score->ssim, score->frame_ssim, camera_poses, controller_.map().grid(), t, config_.attribute_each_frame);
        if (const RoomInfo* room = tracker.current()) room_ssim[room->id].values.push_back(score->ssim);
        emit(tick, t, SsimEvent{score->ssim, score->frame_ssim});
        emit(tick, t, FramesEvent{score->frame.width, score->frame.height, to_bytes(score->frame), to_bytes(score->reconstruction)});
      }
    }

    const RoomTracker::Change change = tracker.update(t, tick == 0 ? 0.0 : period, {obs.odom_pose.x_m, obs.odom_pose.y_m});
    auto room_event = [&](RoomEvent::What what, const std::string& id) {
      const RoomInfo* room = nullptr;
      for (const RoomInfo& r : rooms_)
        if (r.id == id) room = &r;
      emit(tick, t, RoomEvent{what, id, room ? room->kind : "", room && room->anomalous});
    };
    if (change.left) {
      room_event(RoomEvent::What::left, *change.left);
      measure_forgetting(t, tick, change.left);
    }
    if (change.entered) room_event(RoomEvent::What::entered, *change.entered);
    if (change.explored) room_event(RoomEvent::What::explored, *change.explored);

    if (tick % sample_every == 0) {
      const RoomInfo* room = tracker.current();
      report.time_series.push_back({t, obs.odom_pose.x_m, obs.odom_pose.y_m, obs.odom_pose.yaw_rad, coverage,
                                    room ? std::optional<std::string>(room->id) : std::nullopt, last_ssim});
    }

    if (tick >= ticks) break;
    if (const StopReason why = stop_requested_.load(); why != StopReason::none) {
      end_reason = why == StopReason::interrupted ? "interrupted" : "stopped";
      break;
    }
    const planner::ExplorationStep step = controller_.update(obs);
    if (step.replanned) {
      coverage = controller_.grid().free_area_m2();
      emit(tick, t, CoverageEvent{coverage});
      FrontiersEvent frontiers;
      for (const auto& f : controller_.frontiers()) {
        frontiers.centroids.push_back(f.centroid);
        frontiers.costs.push_back(f.cost);
      }
      emit(tick, t, std::move(frontiers));
    }
    if (step.goal_changed && controller_.goal()) {
      emit(tick, t, GoalEvent{*controller_.goal(), controller_.frontiers().empty() ? 0.0 : controller_.frontiers().front().cost,
                              int(controller_.frontiers().size())});
    }
    if (controller_.status() == planner::ExplorationStatus::finished) {
      end_reason = "explored";
      break;
    }
    if (controller_.status() == planner::ExplorationStatus::stuck) {
      end_reason = "stuck";
      break;
    }
    robot_.command(step.command);
    robot_.advance(period);
  }
  robot_.command({});

  report.final_map = controller_.map().project();
  TrialSummary& s = report.summary;
  s.sim_time_s = obs.stamp_s - t0;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  s.path_length_m = path_length;
  s.coverage_m2 = report.final_map.free_area_m2();
  s.bumps = bumps;
  s.rooms_explored = tracker.explored_count();
  s.anomaly_rooms_explored = tracker.anomalous_explored_count();
  s.end_reason = end_reason;
  for (const RoomVisit& v : tracker.visits()) {
    RoomRecord r{v.id, v.kind, v.anomalous, v.explored_s.has_value(), v.entered_s, v.explored_s, v.time_inside_s, 0, std::nullopt, std::nullopt};
    if (const auto it = room_ssim.find(v.id); it != room_ssim.end() && !it->second.values.empty()) {
      r.ssim_samples = int(it->second.values.size());
      r.ssim_mean = it->second.mean();
      r.ssim_std = it->second.stddev();
    }
    report.rooms.push_back(std::move(r));
  }
  emit(tick, s.sim_time_s, EndEvent{end_reason});
  return report;
}

}  // namespace vemx::explorer
