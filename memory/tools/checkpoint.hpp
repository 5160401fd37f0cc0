#pragma once
// A checkpoint file (weights) with its manifest beside it (FILE.json), as vemx-train writes them: the
// manifest decides the architecture, the weights must hash to its id and fit the model.

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "vemx/memory/models.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"

namespace vemx::memory::tools {

/// Refused checkpoints: the message names the file and the reason.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// `learning_rate` > 0 overrides the manifest's (it only matters for training on).
inline ConvLstmAutoencoder load_convlstm_checkpoint(const std::filesystem::path& file, double learning_rate = 0.0) {
  std::ifstream weights_in(file, std::ios::binary), manifest_in(file.string() + ".json");
  if (!weights_in) throw CheckpointError("checkpoint '" + file.string() + "': cannot be read");
  if (!manifest_in) throw CheckpointError("checkpoint '" + file.string() + "': its manifest " + file.string() + ".json is missing");
  const std::vector<char> weights{std::istreambuf_iterator<char>(weights_in), std::istreambuf_iterator<char>()};
  model_store::Manifest manifest;
  try {
    manifest = model_store::manifest_from_json(nlohmann::json::parse(manifest_in));
  } catch (const std::exception& e) {
    throw CheckpointError("checkpoint '" + file.string() + "': " + e.what());
  }
  if (manifest.architecture != "convlstm")
    throw CheckpointError("checkpoint '" + file.string() + "': a " + manifest.architecture + " model, not a convlstm");
  if (model_store::sha256_hex(weights.data(), weights.size()) != manifest.id)
    throw CheckpointError("checkpoint '" + file.string() + "': its sha256 does not match the manifest (corrupt or truncated)");
  ConvLstmConfig config;
  const auto& h = manifest.hyperparameters;
  config.frames = h.value("frames", config.frames);
  config.size = h.value("size", config.size);
  config.layer_norm = h.value("layer_norm", config.layer_norm);
  config.encoder_channels = h.value("encoder_channels", config.encoder_channels);
  config.lstm_channels = h.value("lstm_channels", config.lstm_channels);
  config.bottleneck_channels = h.value("bottleneck_channels", config.bottleneck_channels);
  config.learning_rate = learning_rate > 0 ? learning_rate : h.value("learning_rate", config.learning_rate);
  ConvLstmAutoencoder model(config);
  try {
    model.load_weights(weights);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError("checkpoint '" + file.string() + "': " + e.what());
  }
  return model;
}

}  // namespace vemx::memory::tools
