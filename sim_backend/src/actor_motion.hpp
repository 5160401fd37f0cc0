#pragma once
// Scripted actor motion: along the waypoints at constant speed, pausing at each, looping or going back
// and forth. Stepped in robot time; a step can be proposed and then committed or dropped (the actor waits
// when the robot is in its way), which keeps the motion deterministic.

#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

struct ActorState {
  Vec2 position;
  double heading_rad = 0.0;  ///< direction of travel
  double spin_rad = 0.0;     ///< accumulated turning in place
  double walked_m = 0.0;     ///< distance travelled, drives the gait
  std::size_t target = 0;    ///< index of the waypoint being approached
  int direction = 1;         ///< +1 forward along the path, -1 back (back-and-forth paths)
  double pause_left_s = 0.0;

  double yaw_rad(const Actor& actor) const { return (actor.face_travel ? heading_rad : 0.0) + spin_rad; }
  /// A person's vertical bob: highest mid-stride, two strides per 0.7 m.
  double lift_m(const Actor& actor) const;
};

ActorState initial_state(const Actor& actor);
ActorState step_actor(const Actor& actor, const ActorState& state, double dt_s);

}  // namespace vemx::sim
