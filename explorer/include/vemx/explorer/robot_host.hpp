#pragma once
// Where a trial's robot comes from. The trial manager and vemx-explore ask a host for a trial's robot, the
// rooms to report on and (lstm-learning) the baseline clips, and the host says what it offers; the trial loop
// never names the robot's kind. The simulator (sim_host::SimHost) is one host, a real robot over ROS 2
// (ros2_host::Ros2Host) another; a server holds the hosts its config allows (RobotHosts).

#include <map>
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
  std::string kind;                                     ///< one of vemx::kRobotKinds
  std::vector<std::string> worlds;                      ///< the names a trial may give as its world
  std::vector<std::string> capabilities;                ///< words for the protocol's Welcome ("sim", "robot:ros2")
  robot::ClockMode clock = robot::ClockMode::lockstep;  ///< how its robots' time moves
};

/// A host's own view of a running trial (the ROS 2 host publishes the map, path and frontiers for RViz2).
class HostedView : public TrialObserver {
 public:
  /// The trial about to run, before its first event; it outlives the events.
  virtual void attach(const class Trial& trial) = 0;
};

/// One trial's robot and what its host knows about the place it explores.
struct HostedTrial {
  std::string world;  ///< the place's name, as the report records it
  std::unique_ptr<robot::Robot> robot;
  std::vector<RoomInfo> rooms;       ///< the rooms to report on; empty where the host knows none
  std::string rooms_source;          ///< for the report: "world NAME", "rooms file", "none: why"
  BaselineClips baseline;            ///< lstm-learning's held-out and rehearsal clips; empty otherwise
  std::unique_ptr<HostedView> view;  ///< none where the host shows nothing itself
};

/// A trial on a host's robot, built from the hosted trial as a whole: the robot, the rooms, their source, the
/// baseline clips and the host's own view all go to the trial, so none can be left out. The one way
/// vemx-server, vemx-explore and the benches make a trial.
class HostedRun {
 public:
  /// host.open(config, model), then the trial of `config` on its robot, its world as the host names it (a
  /// world file's own name); the host's view observes it. Throws what open() and Trial's constructor throw.
  HostedRun(class RobotHost& host, TrialConfig config, std::optional<ModelCheckpoint> model);
  HostedRun(const HostedRun&) = delete;
  HostedRun& operator=(const HostedRun&) = delete;

  Trial& trial() { return *trial_; }
  /// Attaches `view` (a recording, a front door's own) to the trial and makes it observe it; it must outlive
  /// the trial's run.
  void add_view(HostedView& view);
  /// The world as the host names it (the report's).
  const std::string& world() const { return hosted_.world; }

 private:
  HostedTrial hosted_;            // the trial holds its robot and view by reference:
  std::unique_ptr<Trial> trial_;  // declared after them, it is destroyed first
};

class RobotHost {
 public:
  virtual ~RobotHost() = default;
  virtual const HostInfo& info() const = 0;
  /// Throws vemx::NotFound (field "world", naming the known ones) unless the host can run a trial there.
  virtual void check_world(const std::string& world) const = 0;
  /// Throws vemx::InvalidArgument naming the field ("robot.domain", "options.robot.sensor_timeout_s") unless
  /// the host can drive `target` (its kind is this host's).
  virtual void check_target(const RobotTarget& target) const = 0;
  /// The physical robot a trial of `config` takes, which no other trial may take while it is queued or runs
  /// ("ros2 domain 7 namespace /tb3_0"); empty where trials share nothing (the simulator).
  virtual std::string exclusive_robot(const TrialConfig& /*config*/) const { return ""; }
  /// The robot for a trial of `config` (its world, seed and condition), with the camera `model` takes (a
  /// blind robot without a model). May be called from several threads at once. Throws vemx::NotFound for an
  /// unknown world and vemx::InvalidArgument for what the host cannot provide.
  virtual HostedTrial open(const TrialConfig& config, const std::optional<ModelCheckpoint>& model) = 0;
};

/// The hosts a server may drive, by kind.
class RobotHosts {
 public:
  /// Adds a host under its info().kind (replacing one of the same kind in its place; a new kind goes last).
  void add(std::unique_ptr<RobotHost> host);
  /// The host of `kind`; throws vemx::FailedPrecondition (field "robot") naming the kinds this server drives.
  RobotHost& get(const std::string& kind) const;
  bool has(const std::string& kind) const;
  std::vector<std::string> kinds() const;
  /// Every host's capabilities, in the order the hosts were added, each once.
  std::vector<std::string> capabilities() const;
  /// Every host's worlds, in the order the hosts were added.
  std::vector<std::string> worlds() const;

 private:
  std::vector<std::unique_ptr<RobotHost>> hosts_;
};

}  // namespace vemx::explorer
