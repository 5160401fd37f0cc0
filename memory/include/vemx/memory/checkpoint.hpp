#pragma once
// A checkpoint's hyperparameters (the "hyperparameters" object of its manifest) to a model configuration
// and back, derived from the configuration's fields(): one key per field, under its name. The model store
// keeps the files; the registry (novelty_model.hpp) decides whether they load.

#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "vemx/common/errors.hpp"
#include "vemx/fields/fields.hpp"
#include "vemx/memory/models.hpp"

namespace vemx::memory {

/// The configuration as a manifest's "hyperparameters" object.
template <typename C>
nlohmann::json hyperparameters_json(const C& config) {
  nlohmann::json j = nlohmann::json::object();
  fields::for_each<C>([&](const auto& field) { j[field.name] = config.*field.member; });
  return j;
}

/// A configuration from a manifest's "hyperparameters" object: missing keys keep their defaults, unknown
/// ones are ignored, no range is checked (validate() does). Throws vemx::InvalidArgument naming a key of the
/// wrong type ("hyperparameters.size: wrong type").
template <typename C>
C config_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw InvalidArgument("hyperparameters", "must be an object");
  C config;
  fields::for_each<C>([&](const auto& field) {
    const auto it = j.find(field.name);
    if (it == j.end()) return;
    using T = typename fields::remove_cvref_t<decltype(field)>::Type;
    try {
      config.*field.member = it->template get<T>();
    } catch (const nlohmann::json::exception&) {
      throw InvalidArgument(fields::join("hyperparameters.", field.name), "wrong type");
    }
  });
  return config;
}

inline ConvLstmConfig convlstm_config_from_json(const nlohmann::json& hyperparameters) { return config_from_json<ConvLstmConfig>(hyperparameters); }
inline VaeConfig vae_config_from_json(const nlohmann::json& hyperparameters) { return config_from_json<VaeConfig>(hyperparameters); }

}  // namespace vemx::memory
