#pragma once
// A simulated TurtleBot3-like robot in a world: differential drive with limits, Bullet collisions and
// laser, an EGL camera and scripted actors. Its clock is lockstep: time moves only inside advance(), so the
// same world, seed and commands give bit-identical observations.

#include <memory>

#include "vemx/common/errors.hpp"
#include "vemx/robot/robot.hpp"
#include "vemx/sim_backend/config.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

/// A configuration value out of range: "field: reason".
class ConfigError : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

class SimRobot final : public robot::Robot {
 public:
  SimRobot(World world, SimConfig config);
  ~SimRobot() override;

  robot::Observation observe() override;
  void command(const robot::Twist& twist) override;
  void advance(double period_s) override;
  double now_s() const override;
  robot::ClockMode clock_mode() const override { return robot::ClockMode::lockstep; }
  robot::MotionLimits limits() const override;
  /// kind "sim", with the world and the seed.
  robot::RobotDescription describe() const override;

  /// Ground truth, which a real robot would not have; reports and tools use it.
  robot::Pose2 true_pose() const;
  /// Moves the robot without physics (tools and tests); refused with false where it would collide.
  bool teleport(const robot::Pose2& pose);
  std::uint32_t bumps() const;
  const World& world() const;
  const SimConfig& config() const;
  /// The room under the robot's centre, or nullptr.
  const Room* current_room() const;

  /// Sensors on their own, for tools and benchmarks: a scan or a frame from any pose at the current time.
  robot::LaserScan scan_from(const robot::Pose2& pose);
  robot::Image render_from(const robot::Pose2& pose);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Draws a collision-free start pose from the world's spawn region (position and yaw uniform).
robot::Pose2 sample_spawn_pose(const World& world, std::uint64_t seed, double robot_radius_m);

/// Validates a configuration; throws ConfigError naming the field.
void validate(const SimConfig& config);

}  // namespace vemx::sim
