#pragma once
// The simulator as a robot host (explorer::RobotHost): a trial's simulated robot in a world, the world's
// rooms, the simulator configured for the trial's model, and (lstm-learning) the baseline clips from the
// memory's training world.

#include <optional>
#include <vector>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim_host {

/// The world the shipped checkpoints were trained on; baseline clips come from drives through it.
inline constexpr const char* kBaselineWorld = "eight_rooms_empty";
/// The drives' seeds: vemx-train's defaults, so the held-out clips are the checkpoint's own held-out set
/// and the rehearsal clips come from its training drive.
inline constexpr std::uint64_t kHeldOutDriveSeed = 1000, kRehearsalDriveSeed = 0;
/// Ticks between two baseline clips of a drive.
inline constexpr int kBaselineClipEveryTicks = 25;

std::vector<explorer::RoomInfo> rooms_of(const sim::World& world);

/// The simulator for a trial: its seed, and the camera the model takes (none for frontier, which is blind).
sim::SimConfig sim_config(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model);

/// The first `count` clips of the baseline world's held-out drive, grey, at `size` x `size` pixels: the views a
/// memory's forgetting is measured on.
std::vector<memory::Clip> held_out_clips(int count, int size);

/// lstm-learning: memory.forgetting_clips held-out and memory.rehearsal_clips rehearsal clips, at the
/// model's frame size; none for the other conditions.
explorer::BaselineClips baseline_clips(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model);

struct SimHostConfig {
  /// Whether a trial's world may also be the path of a world file (vemx-explore). A server takes the shipped
  /// names only, so that a client cannot make it read files.
  bool allow_world_files = false;
};

/// Trials on the simulated robot in the shipped worlds (or world files, when allowed). Stateless: open()
/// may run on several workers at once, each trial with a simulator of its own.
class SimHost final : public explorer::RobotHost {
 public:
  explicit SimHost(SimHostConfig config = {});
  const explorer::HostInfo& info() const override { return info_; }
  /// A shipped name, or with allow_world_files any other name (read as a file when the trial opens).
  void check_world(const std::string& world) const override;
  /// The simulator takes no domain, namespace, rooms file or robot options: refused, naming them.
  void check_target(const explorer::RobotTarget& target) const override;
  /// Loads the world (throws sim::WorldError for a bad file) and builds the trial's simulator.
  explorer::HostedTrial open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) override;

 private:
  SimHostConfig config_;
  explorer::HostInfo info_;
};

}  // namespace vemx::sim_host
