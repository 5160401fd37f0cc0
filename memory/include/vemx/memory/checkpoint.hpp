#pragma once
// A checkpoint's hyperparameters (the "hyperparameters" object of its manifest) to a model configuration
// and back, and the check that a weights file fits the model its manifest names. The model store keeps
// the files; this is what decides whether they load.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx/memory/models.hpp"

namespace vemx::memory {

nlohmann::json hyperparameters_json(const ConvLstmConfig& config);
nlohmann::json hyperparameters_json(const VaeConfig& config);
/// Missing fields keep their defaults; a field of the wrong type throws std::invalid_argument naming it.
ConvLstmConfig convlstm_config_from_json(const nlohmann::json& hyperparameters);
VaeConfig vae_config_from_json(const nlohmann::json& hyperparameters);

/// Loads the weights into a model of `architecture` ("convlstm" or "vae") built from the hyperparameters;
/// throws std::invalid_argument naming the architecture, field or tensor that does not fit.
void check_checkpoint(const std::string& architecture, const nlohmann::json& hyperparameters, const std::vector<char>& weights);

}  // namespace vemx::memory
