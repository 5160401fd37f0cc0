#pragma once
// Bullet collision world of one simulated robot: the static world as one triangle mesh, each actor as a
// moving triangle mesh, the robot as a cylinder. Double precision (bullet-float64). Not thread-safe:
// one per robot.

#include <memory>
#include <vector>

#include "vemx/robot/types.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

class Physics {
 public:
  Physics(const World& world, double robot_radius_m, double robot_height_m);
  ~Physics();
  Physics(const Physics&) = delete;
  Physics& operator=(const Physics&) = delete;

  void set_actor_pose(std::size_t actor, Vec2 position, double yaw_rad);
  /// Whether the robot's cylinder at `pose` penetrates the static world or any actor.
  bool robot_collides(const robot::Pose2& pose);
  /// Whether actor `actor` placed at (position, yaw) would penetrate the robot at `robot_pose`.
  bool actor_hits_robot(std::size_t actor, Vec2 position, double yaw_rad, const robot::Pose2& robot_pose);
  /// Distance to the first surface along the ray, or a negative value when nothing lies within max_range_m.
  double cast_ray(const std::array<double, 3>& origin, double yaw_rad, double max_range_m);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::sim
