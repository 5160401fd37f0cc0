#include "vemx/planner/exploration.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "vemx/common/errors.hpp"

namespace vemx::planner {

namespace {

double distance(Point2 a, const robot::Pose2& p) { return std::hypot(a.x - p.x_m, a.y - p.y_m); }

constexpr int kMaxGoalAttempts = 8;  // frontiers tried per replan when A* finds no path

}  // namespace

const char* to_string(ExplorationStatus status) {
  switch (status) {
    case ExplorationStatus::exploring:
      return "exploring";
    case ExplorationStatus::recovering:
      return "recovering";
    case ExplorationStatus::returning:
      return "returning";
    case ExplorationStatus::finished:
      return "finished";
    case ExplorationStatus::stuck:
      return "stuck";
  }
  return "exploring";
}

const char* to_string(ExplorationPhase phase) {
  switch (phase) {
    case ExplorationPhase::initial_turn:
      return "initial_turn";
    case ExplorationPhase::exploring:
      return "exploring";
    case ExplorationPhase::recovery_backing:
      return "recovery_backing";
    case ExplorationPhase::recovery_turning:
      return "recovery_turning";
    case ExplorationPhase::confirming_finish:
      return "confirming_finish";
    case ExplorationPhase::returning:
      return "returning";
    case ExplorationPhase::finished:
      return "finished";
    case ExplorationPhase::stuck:
      return "stuck";
  }
  return "exploring";
}

ExplorationStatus status_of(ExplorationPhase phase) {
  switch (phase) {
    case ExplorationPhase::initial_turn:
    case ExplorationPhase::exploring:
    case ExplorationPhase::confirming_finish:
      return ExplorationStatus::exploring;
    case ExplorationPhase::recovery_backing:
    case ExplorationPhase::recovery_turning:
      return ExplorationStatus::recovering;
    case ExplorationPhase::returning:
      return ExplorationStatus::returning;
    case ExplorationPhase::finished:
      return ExplorationStatus::finished;
    case ExplorationPhase::stuck:
      return ExplorationStatus::stuck;
  }
  return ExplorationStatus::exploring;
}

void validate(const ExplorationConfig& c) {
  fields::check(c, "exploration.");  // every field's range, from ExplorationConfig::fields()
  require(c.map.band_max_m > c.map.band_min_m, "exploration.map.band_max_m", "must exceed exploration.map.band_min_m");
  require(c.map.clamp_max > c.map.clamp_min, "exploration.map.clamp_max", "must exceed exploration.map.clamp_min");
  require(c.costmap.robot_radius_m > 0, "limits.radius_m", "the robot's radius must be positive");
  require(c.costmap.inflation_radius_m >= c.costmap.robot_radius_m, "exploration.costmap.inflation_radius_m", "must be at least the robot radius");
}

namespace {

/// The costmap's robot is the robot driven: its own radius, which the follower and recovery use too.
ExplorationConfig for_robot(ExplorationConfig config, const robot::MotionLimits& limits) {
  config.costmap.robot_radius_m = limits.radius_m;
  validate(config);
  return config;
}

}  // namespace

ExplorationController::ExplorationController(ExplorationConfig config, robot::MotionLimits limits, GoalDriver driver)
    : config_(for_robot(std::move(config), limits)),
      limits_(limits),
      driver_(driver),
      map_(config_.map),
      follower_(config_.follower, limits),
      blacklist_(config_.blacklist_radius_m, config_.blacklist_duration_s),
      phase_(config_.initial_turn ? ExplorationPhase::initial_turn : ExplorationPhase::exploring) {
  require(!(config_.initial_turn && driver_ == GoalDriver::navigator), "exploration.initial_turn",
          "a turn on the spot is a velocity command; with a navigator (robot.drive nav2) the navigator drives");
}

ExplorationStep ExplorationController::update(const robot::Observation& obs) { return control(obs, false); }

ExplorationStep ExplorationController::steer(const robot::Observation& obs) { return control(obs, true); }

void ExplorationController::plan(const robot::Observation& obs, ExplorationStep& step) {
  if (map_due_) {
    map_due_ = false;
    map_.insert(obs.scan, obs.scan_pose.value_or(obs.odom_pose));
  }
  if (replan_due_) {
    replan_due_ = false;
    replan(obs, step);
  }
}

void ExplorationController::replan_or_defer(const robot::Observation& obs, ExplorationStep& step) {
  if (deferring_)
    replan_due_ = true;
  else
    replan(obs, step);
}

ExplorationStep ExplorationController::control(const robot::Observation& obs, bool defer_planning) {
  ExplorationStep step;
  deferring_ = defer_planning;
  const double now = obs.stamp_s;
  const bool first = !start_pose_;
  const double dt = first ? 0.1 : std::max(1e-3, now - last_stamp_s_);
  last_stamp_s_ = now;
  if (first) {
    start_pose_ = obs.odom_pose;
    stall_anchor_ = obs.odom_pose;
    stall_anchor_s_ = now;
    bumps_seen_ = obs.bumps;
  }
  // The robot's own map, when it has one, replaces the scans mapped here (converted once per new map).
  if (obs.map && obs.map != external_source_) {
    external_source_ = obs.map;
    const robot::MapGrid& m = *obs.map;
    if (m.width <= 0 || m.height <= 0 || m.cells.size() != std::size_t(m.width) * std::size_t(m.height))
      throw std::invalid_argument("observation.map: " + std::to_string(m.cells.size()) + " cells for " + std::to_string(m.width) + " x " +
                                  std::to_string(m.height));
    external_map_.emplace(m.resolution_m, m.origin, m.width, m.height, OccupancyGrid::unknown);
    external_map_->cells = m.cells;
  }
  // A scan is mapped once: a robot whose ticks outpace its laser shows the same scan again.
  const bool scan_new = !last_mapped_scan_s_ || obs.scan.stamp_s != *last_mapped_scan_s_;
  if (!external_map_ && scan_new && now - last_map_update_s_ >= 1.0 / config_.map_update_frequency - 1e-6) {
    last_mapped_scan_s_ = obs.scan.stamp_s;
    if (deferring_)
      map_due_ = true;
    else
      map_.insert(obs.scan, obs.scan_pose.value_or(obs.odom_pose));
    last_map_update_s_ = now;
  }
  switch (phase_) {
    case ExplorationPhase::finished:
    case ExplorationPhase::stuck:
      step.command = follower_.direct({}, dt);
      return step;
    case ExplorationPhase::initial_turn:
      if (first) {
        start_turn(obs, ExplorationPhase::initial_turn);  // the first plan follows once the turn is done
        step.command = turn_command(obs, dt);
        return step;
      }
      [[fallthrough]];
    case ExplorationPhase::recovery_backing:
    case ExplorationPhase::recovery_turning:
    case ExplorationPhase::confirming_finish:
      if (obs.bumps > bumps_seen_) bumps_seen_ = obs.bumps;  // already turning: no new recovery
      step.command = continue_turn(obs, dt, step);
      return step;
    case ExplorationPhase::exploring:
    case ExplorationPhase::returning:
      break;
  }

  const bool navigator = driver_ == GoalDriver::navigator;
  const bool navigator_reached = navigator && take_navigation(now, step);
  if (obs.bumps > bumps_seen_ && navigator) bumps_seen_ = obs.bumps;  // the navigator recovers on its own
  if (obs.bumps > bumps_seen_) {
    bumps_seen_ = obs.bumps;
    start_recovery(obs, step);
    step.command = continue_turn(obs, dt, step);
    return step;
  }

  if (goal_) {
    // Progress is measured along the planned path (refreshed at every replan), not in a straight line: a
    // path that first leads away from the goal, out of a room, still counts as getting closer.
    // A navigator's own measure, along its own path, once its feedback has given one.
    const double d = navigator_distance_m_  ? *navigator_distance_m_
                     : follower_.has_path() ? follower_.path().length_m
                                            : distance(*goal_, obs.odom_pose);
    const bool mapped_more = known_area_m2_ >= progress_.area_mark_m2 + config_.progress_area_m2;
    if (std::isinf(progress_.best_distance_m) || mapped_more) {
      // The first measure towards a new goal is where its progress counts from, not progress: a goal given up
      // on after a recovery, and its successor, must not clear the count of recoveries without progress.
      // So is the map grown on the way: a frontier that recedes as the robot maps towards it (a hall longer
      // than the laser's range) keeps its distance, yet the robot is exploring, not failing.
      progress_ = {d, now, known_area_m2_};
    } else if (d < progress_.best_distance_m - config_.progress_epsilon_m) {
      progress_.best_distance_m = d;
      progress_.last_progress_s = now;
      recoveries_in_a_row_ = 0;
    } else if (now - progress_.last_progress_s > config_.progress_timeout) {
      blacklist_goal(now, step);
    }
  }
  if (navigator || std::hypot(obs.odom_pose.x_m - stall_anchor_.x_m, obs.odom_pose.y_m - stall_anchor_.y_m) > config_.stall_distance_m ||
      !follower_.has_path()) {
    stall_anchor_ = obs.odom_pose;
    stall_anchor_s_ = now;
  } else if (now - stall_anchor_s_ > config_.stall_timeout_s) {
    start_recovery(obs, step);
    step.command = continue_turn(obs, dt, step);
    return step;
  }

  if (navigator ? navigator_reached : follower_.reached(obs.odom_pose)) {
    if (phase_ == ExplorationPhase::returning) {
      set_phase(ExplorationPhase::finished, now);
      follower_.clear();
      goal_.reset();
      step.command = follower_.direct({}, dt);
      return step;
    }
    // A goal reached is done with: if its frontier survived being visited, it cannot be explored from here.
    if (goal_) {
      spdlog::debug("t={:.1f} reached goal ({:.2f}, {:.2f})", now, goal_->x, goal_->y);
      blacklist_.add(*goal_, now);
    }
    recoveries_in_a_row_ = 0;
    blacklist_resets_ = 0;
    replan_now_ = true;
  }
  if (replan_now_ || now - last_replan_s_ >= 1.0 / config_.planner_frequency) replan_or_defer(obs, step);
  if (turning()) {  // the replan found nothing: confirming_finish
    step.command = turn_command(obs, dt);
    return step;
  }
  step.command = navigator ? robot::Twist{} : follower_.compute(obs.odom_pose, obs.scan, dt);
  return step;
}

void ExplorationController::resume(const robot::Observation& obs) {
  progress_ = {std::numeric_limits<double>::infinity(), obs.stamp_s, known_area_m2_};
  left_goals_.clear();
  stall_anchor_ = obs.odom_pose;
  stall_anchor_s_ = obs.stamp_s;
  replan_now_ = true;
}

bool ExplorationController::take_navigation(double now_s, ExplorationStep& step) {
  if (!navigation_) return false;
  const robot::GoalProgress p = *navigation_;
  navigation_.reset();
  if (!goal_) return false;
  switch (p.state) {
    case robot::GoalState::succeeded:
      return true;
    case robot::GoalState::aborted:
    case robot::GoalState::rejected:
      spdlog::debug("t={:.1f} the navigator gave up on goal ({:.2f}, {:.2f}): {}", now_s, goal_->x, goal_->y, robot::to_string(p.state));
      blacklist_goal(now_s, step);
      return false;
    case robot::GoalState::canceled:  // not by vemx (its own cancels come with a new goal): choose again
      goal_.reset();
      follower_.clear();
      replan_now_ = true;
      return false;
    case robot::GoalState::none:
    case robot::GoalState::sent:
    case robot::GoalState::active:
      if (p.distance_remaining_m) navigator_distance_m_ = *p.distance_remaining_m;
      return false;
  }
  return false;
}

void ExplorationController::replan(const robot::Observation& obs, ExplorationStep& step) {
  const double now = obs.stamp_s;
  last_replan_s_ = now;
  replan_now_ = false;
  step.replanned = true;
  blacklist_.expire(now);
  grid_ = map_grid();
  known_area_m2_ = grid_.known_area_m2();
  const Costmap costmap(grid_, config_.costmap);
  const Cell robot_cell = grid_.cell_at({obs.odom_pose.x_m, obs.odom_pose.y_m});
  const DistanceField from_robot = dijkstra(costmap, robot_cell);
  frontiers_ = find_frontiers(costmap, from_robot, obs.odom_pose, config_.frontier, bonus_);
  if (bonus_ && spdlog::should_log(spdlog::level::debug)) {
    int with_bonus = 0;
    const Frontier* largest = nullptr;
    for (const Frontier& f : frontiers_)
      if (f.curiosity_bonus > 0 && (++with_bonus, !largest || f.curiosity_bonus > largest->curiosity_bonus)) largest = &f;
    if (largest)
      spdlog::debug(
          "t={:.1f} curiosity: {} of {} frontiers with a bonus, the largest {:.1f} at ({:.1f}, {:.1f}), cost {:.1f}; cheapest ({:.1f}, {:.1f}) "
          "{:.1f}",
          obs.stamp_s, with_bonus, frontiers_.size(), largest->curiosity_bonus, largest->centroid.x, largest->centroid.y, largest->cost,
          frontiers_.front().centroid.x, frontiers_.front().centroid.y, frontiers_.front().cost);
  }

  if (phase_ == ExplorationPhase::returning) {
    if (auto path = astar(costmap, robot_cell, grid_.cell_at({start_pose_->x_m, start_pose_->y_m}))) {
      follower_.set_path(std::move(*path));
    }
    return;
  }
  if (choose_goal(obs, costmap, from_robot, step)) {
    finish_looked_around_ = false;
    return;
  }
  // Every frontier left is blacklisted: rather than stop early, forget the blacklist and try them again,
  // a few times; only frontiers that keep failing are given up on.
  if (!frontiers_.empty() && blacklist_resets_ < config_.max_blacklist_resets) {
    spdlog::debug("t={:.1f} all {} frontiers blacklisted: clearing the blacklist", now, frontiers_.size());
    ++blacklist_resets_;
    blacklist_.clear();
    if (choose_goal(obs, costmap, from_robot, step)) return;
  }
  follower_.clear();
  goal_.reset();
  if (!finish_looked_around_ && driver_ == GoalDriver::follower) {
    // Before finishing, look around once: a full turn maps what the last scans missed.
    finish_looked_around_ = true;
    start_turn(obs, ExplorationPhase::confirming_finish);
    return;
  }
  if (config_.return_to_start && distance({start_pose_->x_m, start_pose_->y_m}, obs.odom_pose) > config_.follower.goal_tolerance_m) {
    set_phase(ExplorationPhase::returning, now);
    if (auto path = astar(costmap, robot_cell, grid_.cell_at({start_pose_->x_m, start_pose_->y_m}))) {
      goal_ = path->points.back();
      navigator_distance_m_.reset();
      follower_.set_path(std::move(*path));
      step.goal_changed = true;
      return;
    }
  }
  set_phase(ExplorationPhase::finished, now);
}

bool ExplorationController::choose_goal(const robot::Observation& obs, const Costmap& costmap, const DistanceField& from_robot,
                                        ExplorationStep& step) {
  const double now = obs.stamp_s;
  std::vector<const Frontier*> candidates;
  for (const Frontier& f : frontiers_)
    if (!blacklist_.contains(f.goal, now)) candidates.push_back(&f);
  // Against oscillation: the current goal's frontier (the one passing closest to the goal, within
  // goal_match_radius_m; frontiers change shape as they are seen) stays chosen unless another is cheaper
  // by goal_hysteresis.
  if (goal_ && !blacklist_.contains(*goal_, now)) {
    std::size_t match = candidates.size();
    double closest = config_.goal_match_radius_m;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      for (const Cell c : candidates[i]->cells) {
        const Point2 p = costmap.grid().center(c);
        const double d = std::hypot(p.x - goal_->x, p.y - goal_->y);
        if (d < closest) {
          closest = d;
          match = i;
        }
      }
    }
    if (match < candidates.size()) {
      goal_missing_replans_ = 0;
      if (candidates.front()->cost > candidates[match]->cost - config_.goal_hysteresis) std::swap(candidates[0], candidates[match]);
    } else if (++goal_missing_replans_ <= config_.goal_missing_replans) {
      // The goal's frontier is missing from this replan, but the goal is not reached: a frontier near
      // min_frontier_size flickers with the laser's noise, and one with a large curiosity bonus would pull the
      // robot back each time it reappears. The goal is kept for a few replans before it counts as explored.
      if (auto path = path_to(costmap, from_robot, costmap.grid().cell_at(*goal_))) {
        follower_.set_path(std::move(*path));
        return true;
      }
    }
  }
  int attempts = 0;
  for (const Frontier* f : candidates) {
    if (++attempts > kMaxGoalAttempts) break;
    // The Dijkstra tree that measured the frontier distances already holds the optimal path to each.
    if (auto path = path_to(costmap, from_robot, f->goal_cell)) {
      set_goal(f->goal, now, step);
      follower_.set_path(std::move(*path));
      return true;
    }
    blacklist_.add(f->goal, now);
    step.goal_blacklisted = true;
  }
  return false;
}

void ExplorationController::set_goal(Point2 goal, double now_s, ExplorationStep& step) {
  const bool same = goal_ && std::hypot(goal.x - goal_->x, goal.y - goal_->y) <= config_.goal_match_radius_m;
  goal_missing_replans_ = 0;
  if (!same) {
    spdlog::debug("t={:.1f} goal ({:.2f}, {:.2f})", now_s, goal.x, goal.y);
    step.goal_changed = true;
    navigator_distance_m_.reset();
    // A goal switched back to soon after it was left takes up its progress where it was: a robot turning
    // between two goals (frontiers that flicker, bonuses that come and go) makes progress towards neither,
    // and each must still time out.
    if (goal_ && std::isfinite(progress_.best_distance_m)) left_goals_.push_back({*goal_, progress_, now_s});
    std::erase_if(left_goals_, [&](const LeftGoal& g) { return now_s - g.left_s > config_.progress_timeout; });
    const auto back = std::find_if(left_goals_.begin(), left_goals_.end(), [&](const LeftGoal& g) {
      return std::hypot(goal.x - g.goal.x, goal.y - g.goal.y) <= config_.goal_match_radius_m;
    });
    if (back != left_goals_.end()) {
      progress_ = back->progress;
      left_goals_.erase(back);
    } else {
      progress_ = {std::numeric_limits<double>::infinity(), now_s, progress_.area_mark_m2};
    }
  }
  goal_ = goal;
}

void ExplorationController::blacklist_goal(double now_s, ExplorationStep& step) {
  if (!goal_) return;
  spdlog::debug("t={:.1f} blacklisting goal ({:.2f}, {:.2f}): no progress", now_s, goal_->x, goal_->y);
  blacklist_.add(*goal_, now_s);
  step.goal_blacklisted = true;
  goal_.reset();
  navigator_distance_m_.reset();
  follower_.clear();
  replan_now_ = true;
}

void ExplorationController::start_recovery(const robot::Observation& obs, ExplorationStep& step) {
  ++recoveries_in_a_row_;
  if (recoveries_in_a_row_ > config_.max_recoveries) {
    spdlog::debug("t={:.1f} stuck after {} recoveries without progress", obs.stamp_s, config_.max_recoveries);
    set_phase(ExplorationPhase::stuck, obs.stamp_s);
    follower_.clear();
    return;
  }
  spdlog::debug("t={:.1f} recovery {} (bumps {})", obs.stamp_s, recoveries_in_a_row_, obs.bumps);
  step.recovery_started = true;
  // Back off first, where the laser shows room behind.
  const bool room_behind = min_range_in_sector(obs.scan, std::numbers::pi, 0.6) - limits_.radius_m > 0.2;
  start_turn(obs, room_behind ? ExplorationPhase::recovery_backing : ExplorationPhase::recovery_turning);
  // A goal that keeps needing recoveries is given up on.
  if (recoveries_in_a_row_ >= 2) blacklist_goal(obs.stamp_s, step);
}

void ExplorationController::start_turn(const robot::Observation& obs, ExplorationPhase phase) {
  set_phase(phase, obs.stamp_s);
  turn_started_s_ = obs.stamp_s;
  turned_rad_ = 0.0;
}

bool ExplorationController::turning() const {
  return phase_ == ExplorationPhase::initial_turn || phase_ == ExplorationPhase::recovery_backing || phase_ == ExplorationPhase::recovery_turning ||
         phase_ == ExplorationPhase::confirming_finish;
}

robot::Twist ExplorationController::turn_command(const robot::Observation& obs, double dt_s) {
  if (phase_ == ExplorationPhase::recovery_backing) {
    if (obs.stamp_s - turn_started_s_ < config_.recovery_backoff_s && min_range_in_sector(obs.scan, std::numbers::pi, 0.6) - limits_.radius_m > 0.1)
      return follower_.direct({-config_.recovery_backoff_mps, 0.0}, dt_s);
    set_phase(ExplorationPhase::recovery_turning, obs.stamp_s);
  }
  turned_rad_ += std::abs(obs.twist.angular_radps) * dt_s;
  if (turned_rad_ < 2.0 * std::numbers::pi) return follower_.direct({0.0, config_.recovery_turn_radps}, dt_s);
  set_phase(ExplorationPhase::exploring, obs.stamp_s);
  replan_now_ = true;
  stall_anchor_ = obs.odom_pose;
  stall_anchor_s_ = obs.stamp_s;
  return follower_.direct({}, dt_s);
}

robot::Twist ExplorationController::continue_turn(const robot::Observation& obs, double dt_s, ExplorationStep& step) {
  if (!turning()) return follower_.direct({}, dt_s);  // stuck
  const robot::Twist command = turn_command(obs, dt_s);
  if (!turning()) replan_or_defer(obs, step);  // the turn just ended
  return command;
}

void ExplorationController::set_phase(ExplorationPhase phase, double now_s) {
  if (phase == phase_) return;
  spdlog::debug("t={:.1f} {} -> {}", now_s, to_string(phase_), to_string(phase));
  phase_ = phase;
}

}  // namespace vemx::planner
