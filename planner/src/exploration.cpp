#include "vemx/planner/exploration.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace vemx::planner {

namespace {

double distance(Point2 a, const robot::Pose2& p) { return std::hypot(a.x - p.x_m, a.y - p.y_m); }

void require(bool ok, const char* field, const char* reason) {
  if (!ok) throw std::invalid_argument(std::string(field) + ": " + reason);
}

constexpr int kMaxGoalAttempts = 8;  // frontiers tried per replan when A* finds no path

}  // namespace

const char* to_string(ExplorationStatus status) {
  switch (status) {
    case ExplorationStatus::exploring: return "exploring";
    case ExplorationStatus::recovering: return "recovering";
    case ExplorationStatus::returning: return "returning";
    case ExplorationStatus::finished: return "finished";
    case ExplorationStatus::stuck: return "stuck";
  }
  return "exploring";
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

ExplorationController::ExplorationController(ExplorationConfig config, robot::MotionLimits limits)
    : config_(for_robot(std::move(config), limits)),
      limits_(limits),
      map_(config_.map),
      follower_(config_.follower, limits),
      blacklist_(config_.blacklist_radius_m, config_.blacklist_duration_s) {}

ExplorationStep ExplorationController::update(const robot::Observation& obs) {
  ExplorationStep step;
  const double now = obs.stamp_s;
  const double dt = start_pose_ ? std::max(1e-3, now - last_stamp_s_) : 0.1;
  last_stamp_s_ = now;
  if (!start_pose_) {
    start_pose_ = obs.odom_pose;
    stall_anchor_ = obs.odom_pose;
    stall_anchor_s_ = now;
    bumps_seen_ = obs.bumps;
  }
  if (now - last_map_update_s_ >= 1.0 / config_.map_update_frequency - 1e-6) {
    map_.insert(obs.scan, obs.odom_pose);
    last_map_update_s_ = now;
  }
  if (status_ == ExplorationStatus::finished || status_ == ExplorationStatus::stuck) {
    step.command = follower_.direct({}, dt);
    return step;
  }
  if (config_.initial_turn && !initial_turn_done_) {
    initial_turn_done_ = true;
    start_turn(obs, step);  // the first plan follows once the turn is done
    step.command = recovery_command(obs, dt);
    return step;
  }

  if (obs.bumps > bumps_seen_) {
    bumps_seen_ = obs.bumps;
    if (status_ != ExplorationStatus::recovering) start_recovery(obs, step);
  }
  if (status_ == ExplorationStatus::recovering) {
    step.command = recovery_command(obs, dt);
    if (status_ != ExplorationStatus::recovering) replan(obs, step);  // recovery just ended
    return step;
  }

  if (goal_) {
    // Progress is measured along the planned path (refreshed at every replan), not in a straight line: a
    // path that first leads away from the goal, out of a room, still counts as getting closer.
    const double d = follower_.has_path() ? follower_.path().length_m : distance(*goal_, obs.odom_pose);
    if (d < best_goal_distance_m_ - config_.progress_epsilon_m) {
      best_goal_distance_m_ = d;
      last_progress_s_ = now;
      recoveries_in_a_row_ = 0;
    } else if (now - last_progress_s_ > config_.progress_timeout) {
      blacklist_goal(now, step);
    }
  }
  if (std::hypot(obs.odom_pose.x_m - stall_anchor_.x_m, obs.odom_pose.y_m - stall_anchor_.y_m) > config_.stall_distance_m ||
      !follower_.has_path()) {
    stall_anchor_ = obs.odom_pose;
    stall_anchor_s_ = now;
  } else if (now - stall_anchor_s_ > config_.stall_timeout_s) {
    start_recovery(obs, step);
    step.command = recovery_command(obs, dt);
    return step;
  }

  if (follower_.reached(obs.odom_pose)) {
    if (status_ == ExplorationStatus::returning) {
      status_ = ExplorationStatus::finished;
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
  if (replan_now_ || now - last_replan_s_ >= 1.0 / config_.planner_frequency) replan(obs, step);
  if (status_ == ExplorationStatus::recovering) {
    step.command = recovery_command(obs, dt);
    return step;
  }
  step.command = follower_.compute(obs.odom_pose, obs.scan, dt);
  return step;
}

void ExplorationController::replan(const robot::Observation& obs, ExplorationStep& step) {
  const double now = obs.stamp_s;
  last_replan_s_ = now;
  replan_now_ = false;
  step.replanned = true;
  blacklist_.expire(now);
  grid_ = map_.project();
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
      spdlog::debug("t={:.1f} curiosity: {} of {} frontiers with a bonus, the largest {:.1f} at ({:.1f}, {:.1f}), cost {:.1f}; cheapest ({:.1f}, {:.1f}) {:.1f}",
                    obs.stamp_s, with_bonus, frontiers_.size(), largest->curiosity_bonus, largest->centroid.x, largest->centroid.y, largest->cost,
                    frontiers_.front().centroid.x, frontiers_.front().centroid.y, frontiers_.front().cost);
  }

  if (status_ == ExplorationStatus::returning) {
    if (auto path = astar(costmap, robot_cell, grid_.cell_at({start_pose_->x_m, start_pose_->y_m}))) {
      follower_.set_path(std::move(*path));
    }
    return;
  }
  if (choose_goal(obs, costmap, from_robot, step)) {
    confirming_finish_ = false;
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
  if (!confirming_finish_) {
    // Before finishing, look around once: a full turn maps what the last scans missed.
    confirming_finish_ = true;
    start_turn(obs, step);
    return;
  }
  if (config_.return_to_start && distance({start_pose_->x_m, start_pose_->y_m}, obs.odom_pose) > config_.follower.goal_tolerance_m) {
    status_ = ExplorationStatus::returning;
    if (auto path = astar(costmap, robot_cell, grid_.cell_at({start_pose_->x_m, start_pose_->y_m}))) {
      goal_ = path->points.back();
      follower_.set_path(std::move(*path));
      step.goal_changed = true;
      return;
    }
  }
  status_ = ExplorationStatus::finished;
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
  if (goal_ && !candidates.empty()) {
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
    if (match < candidates.size() && candidates.front()->cost > candidates[match]->cost - config_.goal_hysteresis)
      std::swap(candidates[0], candidates[match]);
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
  if (!same) {
    spdlog::debug("t={:.1f} goal ({:.2f}, {:.2f})", now_s, goal.x, goal.y);
    step.goal_changed = true;
    best_goal_distance_m_ = 1e300;
    last_progress_s_ = now_s;
  }
  goal_ = goal;
}

void ExplorationController::blacklist_goal(double now_s, ExplorationStep& step) {
  if (!goal_) return;
  spdlog::debug("t={:.1f} blacklisting goal ({:.2f}, {:.2f}): no progress", now_s, goal_->x, goal_->y);
  blacklist_.add(*goal_, now_s);
  step.goal_blacklisted = true;
  goal_.reset();
  follower_.clear();
  replan_now_ = true;
}

void ExplorationController::start_recovery(const robot::Observation& obs, ExplorationStep& step) {
  ++recoveries_in_a_row_;
  if (recoveries_in_a_row_ > config_.max_recoveries) {
    spdlog::debug("t={:.1f} stuck after {} recoveries without progress", obs.stamp_s, config_.max_recoveries);
    status_ = ExplorationStatus::stuck;
    follower_.clear();
    return;
  }
  spdlog::debug("t={:.1f} recovery {} (bumps {})", obs.stamp_s, recoveries_in_a_row_, obs.bumps);
  start_turn(obs, step);
  // Back off first, where the laser shows room behind.
  recovery_backing_ = min_range_in_sector(obs.scan, std::numbers::pi, 0.6) - limits_.radius_m > 0.2;
  // A goal that keeps needing recoveries is given up on.
  if (recoveries_in_a_row_ >= 2) blacklist_goal(obs.stamp_s, step);
}

void ExplorationController::start_turn(const robot::Observation& obs, ExplorationStep& step) {
  status_ = ExplorationStatus::recovering;
  step.recovery_started = true;
  recovery_started_s_ = obs.stamp_s;
  recovery_turned_rad_ = 0.0;
  recovery_backing_ = false;
}

robot::Twist ExplorationController::recovery_command(const robot::Observation& obs, double dt_s) {
  if (recovery_backing_) {
    if (obs.stamp_s - recovery_started_s_ < config_.recovery_backoff_s &&
        min_range_in_sector(obs.scan, std::numbers::pi, 0.6) - limits_.radius_m > 0.1)
      return follower_.direct({-config_.recovery_backoff_mps, 0.0}, dt_s);
    recovery_backing_ = false;
  }
  recovery_turned_rad_ += std::abs(obs.twist.angular_radps) * dt_s;
  if (recovery_turned_rad_ < 2.0 * std::numbers::pi) return follower_.direct({0.0, config_.recovery_turn_radps}, dt_s);
  status_ = ExplorationStatus::exploring;
  replan_now_ = true;
  stall_anchor_ = obs.odom_pose;
  stall_anchor_s_ = obs.stamp_s;
  return follower_.direct({}, dt_s);
}

}  // namespace vemx::planner
