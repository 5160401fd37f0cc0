#include "actor_motion.hpp"

#include <cmath>
#include <numbers>

#include "geometry.hpp"

namespace vemx::sim {

namespace {
constexpr double kStrideLength_m = 0.35;
constexpr double kBobAmplitude_m = 0.03;
}  // namespace

double ActorState::lift_m(const Actor& actor) const {
  return actor.gait_bob ? kBobAmplitude_m * std::abs(std::sin(std::numbers::pi * walked_m / kStrideLength_m)) : 0.0;
}

ActorState initial_state(const Actor& actor) {
  ActorState state;
  state.position = actor.path.front();
  state.target = actor.path.size() > 1 ? 1 : 0;
  if (actor.path.size() > 1) {
    const Vec2 d = sub(actor.path[1], actor.path[0]);
    state.heading_rad = std::atan2(d.y, d.x);
  }
  return state;
}

ActorState step_actor(const Actor& actor, const ActorState& state, double dt_s) {
  ActorState next = state;
  next.spin_rad = std::remainder(state.spin_rad + actor.spin_radps * dt_s, 2.0 * std::numbers::pi);
  const std::size_t n = actor.path.size();
  if (n < 2) return next;
  if (next.pause_left_s > 0.0) {
    next.pause_left_s = std::max(0.0, next.pause_left_s - dt_s);
    return next;
  }
  const Vec2 goal = actor.path[next.target];
  const Vec2 to_goal = sub(goal, next.position);
  const double remaining = std::hypot(to_goal.x, to_goal.y);
  const double step = actor.speed_mps * dt_s;
  if (remaining > 1e-12) next.heading_rad = std::atan2(to_goal.y, to_goal.x);
  if (step < remaining) {
    next.position = add(next.position, scale(to_goal, step / remaining));
    next.walked_m += step;
    return next;
  }
  // Reached the waypoint: stop there this step, pause, then head for the next one.
  next.position = goal;
  next.walked_m += remaining;
  next.pause_left_s = actor.pause_s;
  if (actor.loop) {
    next.target = (next.target + 1) % n;
  } else {
    if ((next.direction > 0 && next.target + 1 == n) || (next.direction < 0 && next.target == 0)) next.direction = -next.direction;
    next.target = std::size_t(std::ptrdiff_t(next.target) + next.direction);
  }
  return next;
}

}  // namespace vemx::sim
