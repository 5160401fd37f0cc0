#pragma once
// What a host needs to run an explorer::Trial on the simulated robot: the world's rooms, the simulator
// configured for the trial, and (lstm-learning) the baseline clips from the memory's training world.

#include <optional>
#include <vector>

#include "vemx/explorer/trial.hpp"
#include "vemx/sim/sim_robot.hpp"
#include "vemx/sim/world.hpp"

namespace vemx::sim_trial {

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

/// lstm-learning: memory.forgetting_clips held-out and memory.rehearsal_clips rehearsal clips, at the
/// model's frame size; none for the other conditions.
explorer::BaselineClips baseline_clips(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model);

}  // namespace vemx::sim_trial
