#pragma once
// Every numeric and boolean tunable of a trial under one dotted name ("exploration.frontier.gain_scale"),
// so that a YAML config, a protocol request's options and a command line can all set them the same way.
// The table is derived from the config structs' field lists (TrialConfig::fields(), vemx/fields/fields.hpp).

#include <set>
#include <string>
#include <vector>

#include "vemx/explorer/trial.hpp"

namespace vemx::explorer {

struct SettingInfo {
  std::string name;           ///< dotted path below TrialConfig, e.g. "exploration.costmap.safety_margin_m"
  std::string type;           ///< "double", "int", "bool" or the choices, e.g. "paper|reference"
  std::string default_value;  ///< the value in a default-constructed TrialConfig
  std::string unit;           ///< "s", "m", "Hz", ...; empty for counts, ratios, flags and choices
  std::string range;          ///< a number's valid interval, e.g. "(0, 1]" or "(0, inf)"; empty for any number, a bool or a choice
  std::string doc;            ///< one line
  std::string requirement;    ///< what validate() says of a value out of range, e.g. "must be in (0, 1]"; empty for a bool
};

/// Every setting, in the order of the field lists (TrialConfig::fields() and its sections', depth first).
const std::vector<SettingInfo>& trial_settings();

/// Sets one setting from text ("0.5", "12", "true"). Throws std::invalid_argument naming the setting when
/// the name is unknown or the text is not a value of its type; the config is unchanged then. It does not
/// validate ranges: run validate(TrialConfig) once every setting is applied.
void apply_setting(TrialConfig& config, const std::string& name, const std::string& value);
/// The one coupling between settings (PROTOCOL.md §5.2), once the settings given together (a request's
/// options, a --set list, a config file's trial section) are applied: a curiosity.ssim_threshold given
/// without memory.checkpoint_threshold overrides the checkpoint's own threshold. Both given: each as given,
/// so that --print-config's output read back means what it printed.
void apply_threshold_override(TrialConfig& config, const std::set<std::string>& given);

/// Why `name` is no trial setting: "no such trial setting; did you mean NEAREST? (vemx-server --print-config
/// lists every trial setting under trial:)", the nearest names by edit distance where some are close; for a
/// trial's own field (minutes, world, condition, seed, model), the option that gives it.
std::string unknown_setting_reason(const std::string& name);

/// The current value of a setting as text. Throws std::invalid_argument for an unknown name.
std::string setting_value(const TrialConfig& config, const std::string& name);

}  // namespace vemx::explorer
