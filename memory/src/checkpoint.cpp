#include "vemx/memory/checkpoint.hpp"

#include <stdexcept>

namespace vemx::memory {

namespace {

template <typename T>
void read(const nlohmann::json& j, const char* field, T& value) {
  if (!j.is_object()) throw std::invalid_argument("hyperparameters: must be an object");
  const auto it = j.find(field);
  if (it == j.end()) return;
  try {
    value = it->get<T>();
  } catch (const nlohmann::json::exception&) {
    throw std::invalid_argument(std::string("hyperparameters.") + field + ": wrong type");
  }
}

}  // namespace

nlohmann::json hyperparameters_json(const ConvLstmConfig& c) {
  return {{"frames", c.frames},
          {"size", c.size},
          {"layer_norm", c.layer_norm},
          {"encoder_channels", c.encoder_channels},
          {"lstm_channels", c.lstm_channels},
          {"bottleneck_channels", c.bottleneck_channels},
          {"learning_rate", c.learning_rate}};
}

nlohmann::json hyperparameters_json(const VaeConfig& c) {
  return {{"size", c.size}, {"latent", c.latent}, {"mse_weight", c.mse_weight}, {"learning_rate", c.learning_rate}};
}

ConvLstmConfig convlstm_config_from_json(const nlohmann::json& j) {
  ConvLstmConfig c;
  read(j, "frames", c.frames);
  read(j, "size", c.size);
  read(j, "layer_norm", c.layer_norm);
  read(j, "encoder_channels", c.encoder_channels);
  read(j, "lstm_channels", c.lstm_channels);
  read(j, "bottleneck_channels", c.bottleneck_channels);
  read(j, "learning_rate", c.learning_rate);
  return c;
}

VaeConfig vae_config_from_json(const nlohmann::json& j) {
  VaeConfig c;
  read(j, "size", c.size);
  read(j, "latent", c.latent);
  read(j, "mse_weight", c.mse_weight);
  read(j, "learning_rate", c.learning_rate);
  return c;
}

void check_checkpoint(const std::string& architecture, const nlohmann::json& hyperparameters, const std::vector<char>& weights) {
  if (architecture == "convlstm") {
    ConvLstmAutoencoder(convlstm_config_from_json(hyperparameters)).load_weights(weights);
  } else if (architecture == "vae") {
    VaeBaseline(vae_config_from_json(hyperparameters)).load_weights(weights);
  } else {
    throw std::invalid_argument("architecture: '" + architecture + "' is neither convlstm nor vae");
  }
}

}  // namespace vemx::memory
