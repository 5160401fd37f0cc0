#pragma once
// Where a trial's robot comes from. The trial manager and vemx-explore ask a host for a trial's robot, the
// rooms to report on and (lstm-learning) the baseline clips, and the host says what it offers; the trial loop
// never names the robot's kind. The simulator (sim_trial::SimHost) is one host; a real robot over ROS 2 is
// meant to be another, with no change above this interface.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vemx/explorer/rooms.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/visual_memory.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::explorer {

/// What a host offers: what a server advertises and checks requests against.
struct HostInfo {
  std::string kind;                                     ///< "sim": the simulated robot
  std::vector<std::string> worlds;                      ///< the names a trial may give as its world
  std::vector<std::string> capabilities;                ///< words for the protocol's Welcome (e.g. "sim")
  robot::ClockMode clock = robot::ClockMode::lockstep;  ///< how its robots' time moves
};

/// One trial's robot and what its host knows about the place it explores.
struct HostedTrial {
  std::string world;  ///< the place's name, as the report records it
  std::unique_ptr<robot::Robot> robot;
  std::vector<RoomInfo> rooms;  ///< the rooms to report on; empty where the host knows none
  BaselineClips baseline;       ///< lstm-learning's held-out and rehearsal clips; empty otherwise
};

class RobotHost {
 public:
  virtual ~RobotHost() = default;
  virtual const HostInfo& info() const = 0;
  /// Throws vemx::NotFound (field "world", naming the known ones) unless the host can run a trial there.
  virtual void check_world(const std::string& world) const = 0;
  /// The robot for a trial of `config` (its world, seed and condition), with the camera `model` takes (a
  /// blind robot without a model). May be called from several threads at once. Throws vemx::NotFound for an
  /// unknown world and vemx::InvalidArgument for what the host cannot provide.
  virtual HostedTrial open(const TrialConfig& config, const std::optional<ModelCheckpoint>& model) = 0;
};

}  // namespace vemx::explorer
