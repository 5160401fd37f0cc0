#include "vemx/explorer/settings.hpp"

#include <stdexcept>

#include "vemx/common/nearest.hpp"
#include "vemx/fields/fields.hpp"

namespace vemx::explorer {

namespace {

// The table is derived from TrialConfig::fields() and its sections' lists: a setting is added by adding
// its field to its struct's list, nothing here.
const std::vector<fields::Setting<TrialConfig>>& table() {
  static const std::vector<fields::Setting<TrialConfig>> settings = fields::flatten<TrialConfig>();
  return settings;
}

const fields::Setting<TrialConfig>& find(const std::string& name) {
  for (const auto& s : table())
    if (name == s.name) return s;
  throw InvalidArgument(name, unknown_setting_reason(name));
}

}  // namespace

std::string unknown_setting_reason(const std::string& name) {
  // The server's config file holds the settings under its trial: block, by the same names as here.
  const bool config_prefix = name.rfind("trial.", 0) == 0;
  const std::string bare = config_prefix ? name.substr(6) : name;
  // A trial's own fields, which its request names (vemx-explore's and vemx trial start's options), not --set.
  for (const char* own : {"minutes", "world", "condition", "seed", "model"})
    if (bare == own) return fields::join("not a trial setting: give the trial's --", own, " (StartTrial's ", own, ")");
  std::vector<std::string> names;
  for (const auto& s : table()) names.push_back(s.name);
  std::string reason = "no such trial setting";
  if (const std::vector<std::string> near = nearest_names(bare, names); !near.empty())
    reason.append("; did you mean ").append(one_of(near)).append("?");
  reason.append(config_prefix ? " (settings are named without the config file's 'trial.'; vemx-server --print-config lists them all under trial:)"
                              : " (vemx-server --print-config lists them all under trial:)");
  return reason;
}

const std::vector<SettingInfo>& trial_settings() {
  static const std::vector<SettingInfo> infos = [] {
    std::vector<SettingInfo> out;
    const TrialConfig defaults;
    for (const auto& s : table()) out.push_back({s.name, s.type, s.get(defaults), s.unit, s.range, s.doc, s.requirement});
    return out;
  }();
  return infos;
}

void apply_setting(TrialConfig& config, const std::string& name, const std::string& value) { find(name).set(config, value); }

void apply_threshold_override(TrialConfig& config, const std::set<std::string>& given) {
  if (given.count("curiosity.ssim_threshold") && !given.count("memory.checkpoint_threshold")) config.memory.checkpoint_threshold = false;
}

std::string setting_value(const TrialConfig& config, const std::string& name) { return find(name).get(config); }

}  // namespace vemx::explorer
