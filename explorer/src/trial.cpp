#include "vemx/explorer/trial.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace vemx::explorer {

namespace {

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
  require(c.tick_hz > 0 && c.tick_hz <= 1000, "tick_hz", "must be in (0, 1000]");
  require(c.time_series_hz > 0 && c.time_series_hz <= c.tick_hz, "time_series_hz", "must be in (0, tick_hz]");
  require(c.room_rule.dwell_s >= 0, "room_rule.dwell_s", "must not be negative");
  require(c.condition == Condition::frontier, "condition",
          std::string("'") + to_string(c.condition) + "' needs the episodic memory, which this build does not have yet; use 'frontier'");
  planner::validate(c.exploration);
}

Trial::Trial(TrialConfig config, robot::Robot& robot, std::vector<RoomInfo> rooms)
    : config_((validate(config), std::move(config))),
      robot_(robot),
      rooms_(std::move(rooms)),
      controller_(config_.exploration, robot.limits()) {}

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
  RoomTracker tracker(rooms_, config_.room_rule);

  std::string end_reason = "time_limit";
  double coverage = 0.0, path_length = 0.0;
  std::uint32_t bumps = 0;
  robot::Observation obs;
  int tick = 0;
  const double t0 = robot_.now_s();
  for (;; ++tick) {
    obs = robot_.observe();
    const double t = obs.stamp_s - t0;
    if (tick == 0) report.summary.start_pose = obs.odom_pose;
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

    const RoomTracker::Change change = tracker.update(t, tick == 0 ? 0.0 : period, {obs.odom_pose.x_m, obs.odom_pose.y_m});
    auto room_event = [&](RoomEvent::What what, const std::string& id) {
      const RoomInfo* room = nullptr;
      for (const RoomInfo& r : rooms_)
        if (r.id == id) room = &r;
      emit(tick, t, RoomEvent{what, id, room ? room->kind : "", room && room->anomalous});
    };
    if (change.left) room_event(RoomEvent::What::left, *change.left);
    if (change.entered) room_event(RoomEvent::What::entered, *change.entered);
    if (change.explored) room_event(RoomEvent::What::explored, *change.explored);

    if (tick % sample_every == 0) {
      const RoomInfo* room = tracker.current();
      report.time_series.push_back({t, obs.odom_pose.x_m, obs.odom_pose.y_m, obs.odom_pose.yaw_rad, coverage,
                                    room ? std::optional<std::string>(room->id) : std::nullopt, std::nullopt});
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
  for (const RoomVisit& v : tracker.visits())
    report.rooms.push_back({v.id, v.kind, v.anomalous, v.explored_s.has_value(), v.entered_s, v.explored_s, v.time_inside_s});
  emit(tick, s.sim_time_s, EndEvent{end_reason});
  return report;
}

}  // namespace vemx::explorer
