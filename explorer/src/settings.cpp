#include "vemx/explorer/settings.hpp"

#include <stdexcept>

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
  throw InvalidArgument(name, "no such trial setting");
}

}  // namespace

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

void settle_coupled_settings(TrialConfig& config, const std::set<std::string>& given) {
  if (given.count("curiosity.ssim_threshold") && !given.count("memory.checkpoint_threshold")) config.memory.checkpoint_threshold = false;
}

std::string setting_value(const TrialConfig& config, const std::string& name) { return find(name).get(config); }

}  // namespace vemx::explorer
