#pragma once
// A checkpoint file (weights) with its manifest beside it (FILE.json), as vemx-train writes them: the
// manifest decides the architecture, the weights must hash to its id and fit the model.

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"

namespace vemx::memory::tools {

/// Refused checkpoints: the message names the file and the reason.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads FILE and FILE.json and checks the architecture and the sha256.
inline model_store::CheckpointFile read_checkpoint(const std::filesystem::path& file, const std::string& architecture) {
  model_store::CheckpointFile checkpoint;
  try {
    checkpoint = model_store::read_checkpoint_file(file);
  } catch (const model_store::StoreError& e) {
    throw CheckpointError(e.what());
  }
  if (checkpoint.manifest.architecture != architecture)
    throw CheckpointError("checkpoint '" + file.string() + "': a " + checkpoint.manifest.architecture + " model, not a " + architecture);
  return checkpoint;
}

/// The model of a checkpoint: `Config` from its hyperparameters (`adjust` may change it), then the weights.
template <typename Model, typename Config, typename Adjust>
Model load_model(const std::filesystem::path& file, const char* architecture, Config (*config_from_json)(const nlohmann::json&), Adjust adjust) {
  const model_store::CheckpointFile checkpoint = read_checkpoint(file, architecture);
  try {
    Config config = config_from_json(checkpoint.manifest.hyperparameters);
    adjust(config);
    Model model(config);
    model.load_weights(checkpoint.weights);
    return model;
  } catch (const std::invalid_argument& e) {
    throw CheckpointError("checkpoint '" + file.string() + "': " + e.what());
  }
}

/// `learning_rate` > 0 overrides the manifest's (it only matters for training on).
inline ConvLstmAutoencoder load_convlstm_checkpoint(const std::filesystem::path& file, double learning_rate = 0.0) {
  return load_model<ConvLstmAutoencoder>(file, "convlstm", &convlstm_config_from_json, [&](ConvLstmConfig& c) {
    if (learning_rate > 0) c.learning_rate = learning_rate;
  });
}

inline VaeBaseline load_vae_checkpoint(const std::filesystem::path& file) {
  return load_model<VaeBaseline>(file, "vae", &vae_config_from_json, [](VaeConfig&) {});
}

}  // namespace vemx::memory::tools
