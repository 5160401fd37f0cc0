#include "vemx/explorer/trial_request.hpp"

#include <cmath>
#include <set>

#include "vemx/common/conditions.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/explorer/settings.hpp"
#include "vemx/memory/novelty_model.hpp"

namespace vemx::explorer {

TrialConfig resolve_trial(const TrialConfig& defaults, const TrialRequest& request, const TrialLimits& limits, const FrontDoorChecks& checks) {
  const auto condition = condition_from_string(request.condition);
  if (!condition) throw InvalidArgument("condition", "unknown condition '" + request.condition + "' (known: " + condition_names() + ")");
  const double minutes = requested_minutes(request, limits);
  if (!(minutes > 0) || !std::isfinite(minutes) || minutes > limits.max_minutes)
    throw InvalidArgument("minutes", fields::requirement(fields::open_closed(0, limits.max_minutes), ""));

  TrialConfig config = defaults;
  config.world = request.world;
  config.condition = *condition;
  config.seed = request.seed;
  config.duration_s = minutes * 60.0;
  config.robot = request.robot;
  std::set<std::string> given;
  for (const auto& [name, value] : request.settings) {
    if (name.rfind(kRobotOptionPrefix, 0) == 0) {  // the robot host's own, checked by it
      config.robot.options[name] = value;
      continue;
    }
    try {
      apply_setting(config, name, value);
    } catch (const InvalidArgument& e) {  // the setting's own name and the reason
      throw InvalidArgument(limits.settings_field + e.field(), e.reason());
    }
    given.insert(name);
  }
  apply_threshold_override(config, given);
  if (checks) checks(config);
  validate(config);                              // InvalidArgument naming the setting
  if (config.duration_s * config.tick_hz < 1.0)  // a trial of no tick has nothing to report
    throw InvalidArgument("minutes", "must last at least one tick (" + fields::format_number(1.0 / config.tick_hz) + " s of robot time at tick_hz " +
                                         fields::format_number(config.tick_hz) + ")");
  return config;
}

std::string model_architecture(const TrialConfig& config, bool model_given) {
  const std::string architecture = architecture_for(config.condition);
  if (architecture.empty() && model_given)
    throw InvalidArgument("model", std::string("the ") + to_string(config.condition) + " condition uses no model");
  return architecture;
}

void check_architecture(const TrialConfig& config, const ModelCheckpoint& model) {
  const std::string architecture = architecture_for(config.condition);
  if (model.architecture != architecture)
    throw IncompatibleModel(
        "model", std::string("the ") + to_string(config.condition) + " condition needs a " + architecture + " model, not a " + model.architecture);
}

ModelCheckpoint checkpoint_of(const model_store::Manifest& manifest, std::vector<char> weights) {
  return {manifest.id,
          manifest.architecture,
          manifest.hyperparameters,
          std::move(weights),
          model_store::novelty_threshold_of(manifest),
          model_store::novelty_threshold_score_of(manifest)};
}

void check_model(const TrialConfig& config, const ModelCheckpoint& model) {
  check_architecture(config, model);
  try {
    memory::novelty_models().check(model.architecture, model.hyperparameters, model.weights);
  } catch (const std::exception& e) {
    throw IncompatibleModel("model", e.what());
  }
}

}  // namespace vemx::explorer
