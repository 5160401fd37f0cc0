#include "vemx/memory/checkpoint.hpp"

#include <stdexcept>
#include <string>
#include <type_traits>

namespace vemx::memory {

namespace {

// The hyperparameters JSON is derived from each config's fields(): one key per field, under its name.

template <typename C>
nlohmann::json to_json(const C& config) {
  nlohmann::json j = nlohmann::json::object();
  fields::for_each<C>([&](const auto& field) { j[field.name] = config.*field.member; });
  return j;
}

/// Missing fields keep their defaults; a field of the wrong type throws std::invalid_argument naming it.
template <typename C>
C from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("hyperparameters: must be an object");
  C config;
  fields::for_each<C>([&](const auto& field) {
    const auto it = j.find(field.name);
    if (it == j.end()) return;
    using T = typename std::remove_cvref_t<decltype(field)>::Type;
    try {
      config.*field.member = it->template get<T>();
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument(std::string("hyperparameters.") + field.name + ": wrong type");
    }
  });
  return config;
}

}  // namespace

void validate(const ConvLstmConfig& c) {
  fields::check(c);
  if (c.size % 8 != 0) throw std::invalid_argument("size: must be a multiple of 8");
}

void validate(const VaeConfig& c) {
  fields::check(c);
  if (c.size % 16 != 0) throw std::invalid_argument("size: must be a multiple of 16");
}

nlohmann::json hyperparameters_json(const ConvLstmConfig& c) { return to_json(c); }
nlohmann::json hyperparameters_json(const VaeConfig& c) { return to_json(c); }
ConvLstmConfig convlstm_config_from_json(const nlohmann::json& j) { return from_json<ConvLstmConfig>(j); }
VaeConfig vae_config_from_json(const nlohmann::json& j) { return from_json<VaeConfig>(j); }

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
