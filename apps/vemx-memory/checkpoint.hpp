#pragma once
// A checkpoint file (weights) with its manifest beside it (FILE.json), as vemx-train writes them: the
// manifest decides the architecture (one of memory's registry), the weights must hash to its id and fit the
// model.

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/novelty_threshold.hpp"
#include "vemx/model_store/store.hpp"

namespace vemx::memory::tools {

/// Refused checkpoints: the message names the file and the reason.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads FILE and FILE.json and checks the sha256, that the registry knows the architecture and, unless
/// `architecture` is empty, that it is that one.
inline model_store::CheckpointFile read_checkpoint(const std::filesystem::path& file, const std::string& architecture = "") {
  model_store::CheckpointFile checkpoint;
  try {
    checkpoint = model_store::read_checkpoint_file(file, &is_architecture);
  } catch (const model_store::StoreError& e) {
    throw CheckpointError(e.what());
  }
  if (!architecture.empty() && checkpoint.manifest.architecture != architecture)
    throw CheckpointError("checkpoint '" + file.string() + "': a " + checkpoint.manifest.architecture + " model, not a " + architecture);
  return checkpoint;
}

struct LoadedCheckpoint {
  model_store::Manifest manifest;
  std::unique_ptr<NoveltyModel> model;
};

/// The model of a checkpoint (read as read_checkpoint() does): the registry makes it from the manifest's
/// hyperparameters with `overrides` set over them (a learning rate to train on with), then loads the weights.
inline LoadedCheckpoint load_checkpoint(const std::filesystem::path& file, const std::string& architecture = "",
                                        const nlohmann::json& overrides = nlohmann::json::object()) {
  model_store::CheckpointFile checkpoint = read_checkpoint(file, architecture);
  try {
    nlohmann::json hyperparameters = checkpoint.manifest.hyperparameters;
    if (hyperparameters.is_object())
      for (const auto& [key, value] : overrides.items()) hyperparameters[key] = value;
    std::unique_ptr<NoveltyModel> model = novelty_models().load(checkpoint.manifest.architecture, hyperparameters, checkpoint.weights);
    return {std::move(checkpoint.manifest), std::move(model)};
  } catch (const std::invalid_argument& e) {
    throw CheckpointError("checkpoint '" + file.string() + "': " + e.what());
  }
}

/// The manifest's record of a threshold derived by memory's rule from held-out clips of `source` (a drive:
/// "eight_rooms_empty drive seed 1000"; footage: "video vtest.avi frames 510:600").
inline model_store::NoveltyThreshold threshold_record(const HeldOutSsim& held_out, const std::string& source) {
  return {novelty_threshold(held_out), novelty_threshold_rule(held_out), source, held_out.mean, held_out.stddev};
}
/// Of a drive in `world` with `seed`.
inline model_store::NoveltyThreshold threshold_record(const HeldOutSsim& held_out, const std::string& world, std::uint64_t seed) {
  return threshold_record(held_out, world + " drive seed " + std::to_string(seed));
}

}  // namespace vemx::memory::tools
