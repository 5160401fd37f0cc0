#include "vemx/explorer/settings.hpp"

#include <charconv>
#include <functional>
#include <stdexcept>
#include <variant>

namespace vemx::explorer {

namespace {

using Ref = std::variant<double*, int*, bool*, planner::CuriosityMode*, memory::SsimMode*, planner::PlaceStatistic*>;

struct Setting {
  const char* name;
  std::function<Ref(TrialConfig&)> ref;
};

#define VEMX_SETTING(path) Setting{#path, [](TrialConfig& c) -> Ref { return &c.path; }}

const std::vector<Setting>& table() {
  static const std::vector<Setting> settings = {
      VEMX_SETTING(tick_hz),
      VEMX_SETTING(time_series_hz),
      VEMX_SETTING(room_rule.dwell_s),
      VEMX_SETTING(exploration.planner_frequency),
      VEMX_SETTING(exploration.map_update_frequency),
      VEMX_SETTING(exploration.progress_timeout),
      VEMX_SETTING(exploration.progress_epsilon_m),
      VEMX_SETTING(exploration.blacklist_radius_m),
      VEMX_SETTING(exploration.blacklist_duration_s),
      VEMX_SETTING(exploration.goal_hysteresis),
      VEMX_SETTING(exploration.goal_match_radius_m),
      VEMX_SETTING(exploration.return_to_start),
      VEMX_SETTING(exploration.initial_turn),
      VEMX_SETTING(exploration.stall_timeout_s),
      VEMX_SETTING(exploration.stall_distance_m),
      VEMX_SETTING(exploration.max_recoveries),
      VEMX_SETTING(exploration.max_blacklist_resets),
      VEMX_SETTING(exploration.recovery_backoff_s),
      VEMX_SETTING(exploration.recovery_backoff_mps),
      VEMX_SETTING(exploration.recovery_turn_radps),
      VEMX_SETTING(exploration.map.resolution_m),
      VEMX_SETTING(exploration.map.laser_height_m),
      VEMX_SETTING(exploration.map.band_min_m),
      VEMX_SETTING(exploration.map.band_max_m),
      VEMX_SETTING(exploration.map.prob_hit),
      VEMX_SETTING(exploration.map.prob_miss),
      VEMX_SETTING(exploration.map.clamp_min),
      VEMX_SETTING(exploration.map.clamp_max),
      VEMX_SETTING(exploration.costmap.robot_radius_m),
      VEMX_SETTING(exploration.costmap.safety_margin_m),
      VEMX_SETTING(exploration.costmap.inflation_radius_m),
      VEMX_SETTING(exploration.costmap.cost_scaling_factor),
      VEMX_SETTING(exploration.costmap.inflation_weight),
      VEMX_SETTING(exploration.frontier.potential_scale),
      VEMX_SETTING(exploration.frontier.orientation_scale),
      VEMX_SETTING(exploration.frontier.gain_scale),
      VEMX_SETTING(exploration.frontier.min_frontier_size),
      VEMX_SETTING(exploration.follower.lookahead_m),
      VEMX_SETTING(exploration.follower.goal_tolerance_m),
      VEMX_SETTING(exploration.follower.rotate_in_place_rad),
      VEMX_SETTING(exploration.follower.angular_gain),
      VEMX_SETTING(exploration.follower.stop_distance_m),
      VEMX_SETTING(memory.ssim.mode),
      VEMX_SETTING(memory.copy_every_frames),
      VEMX_SETTING(memory.score_every_ticks),
      VEMX_SETTING(memory.learn_every_clips),
      VEMX_SETTING(memory.forgetting_clips),
      VEMX_SETTING(memory.rehearsal_clips),
      VEMX_SETTING(memory.rehearsal_per_step),
      VEMX_SETTING(curiosity.mode),
      VEMX_SETTING(curiosity.ssim_threshold),
      VEMX_SETTING(curiosity.paper_gain),
      VEMX_SETTING(curiosity.reference_gain),
      VEMX_SETTING(curiosity.view_range_m),
      VEMX_SETTING(curiosity.hfov_rad),
      VEMX_SETTING(curiosity.view_rays),
      VEMX_SETTING(curiosity.cell_m),
      VEMX_SETTING(curiosity.match_radius_m),
      VEMX_SETTING(curiosity.front_half_angle_rad),
      VEMX_SETTING(curiosity.latency_s),
      VEMX_SETTING(curiosity.sample_lifetime_s),
      VEMX_SETTING(curiosity.place_statistic),
      VEMX_SETTING(curiosity.max_bonus),
      VEMX_SETTING(camera_forward_m),
      VEMX_SETTING(attribute_each_frame),
  };
  return settings;
}

#undef VEMX_SETTING

const Setting& find(const std::string& name) {
  for (const Setting& s : table())
    if (name == s.name) return s;
  throw std::invalid_argument(name + ": no such trial setting");
}

std::string format(Ref ref) {
  if (auto* d = std::get_if<double*>(&ref)) {
    char buffer[32];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, **d);  // shortest text that reads back exactly
    return std::string(buffer, r.ptr);
  }
  if (auto* i = std::get_if<int*>(&ref)) return std::to_string(**i);
  if (auto* m = std::get_if<planner::CuriosityMode*>(&ref)) return planner::to_string(**m);
  if (auto* m = std::get_if<memory::SsimMode*>(&ref)) return std::string(memory::to_string(**m));
  if (auto* p = std::get_if<planner::PlaceStatistic*>(&ref)) return planner::to_string(**p);
  return *std::get<bool*>(ref) ? "true" : "false";
}

const char* type_of(Ref ref) {
  if (std::holds_alternative<double*>(ref)) return "double";
  if (std::holds_alternative<int*>(ref)) return "int";
  if (std::holds_alternative<planner::CuriosityMode*>(ref)) return "paper|reference";
  if (std::holds_alternative<memory::SsimMode*>(ref)) return "gaussian|skimage";
  if (std::holds_alternative<planner::PlaceStatistic*>(ref)) return "lowest|newest|mean";
  return "bool";
}

}  // namespace

const std::vector<SettingInfo>& trial_settings() {
  static const std::vector<SettingInfo> infos = [] {
    std::vector<SettingInfo> out;
    TrialConfig defaults;
    for (const Setting& s : table()) {
      const Ref ref = s.ref(defaults);
      out.push_back({s.name, type_of(ref), format(ref)});
    }
    return out;
  }();
  return infos;
}

void apply_setting(TrialConfig& config, const std::string& name, const std::string& value) {
  const Ref ref = find(name).ref(config);
  const char* first = value.data();
  const char* last = value.data() + value.size();
  auto refuse = [&](const char* expected) { throw std::invalid_argument(name + ": '" + value + "' is not " + expected); };
  if (auto* d = std::get_if<double*>(&ref)) {
    double parsed = 0;
    const auto r = std::from_chars(first, last, parsed);
    if (r.ec != std::errc() || r.ptr != last) refuse("a number");
    **d = parsed;
  } else if (auto* i = std::get_if<int*>(&ref)) {
    int parsed = 0;
    const auto r = std::from_chars(first, last, parsed);
    if (r.ec != std::errc() || r.ptr != last) refuse("an integer");
    **i = parsed;
  } else if (auto* mode = std::get_if<planner::CuriosityMode*>(&ref)) {
    if (value != "paper" && value != "reference") refuse("paper or reference");
    **mode = planner::curiosity_mode_from_string(value);
  } else if (auto* ssim_mode = std::get_if<memory::SsimMode*>(&ref)) {
    if (value != "gaussian" && value != "skimage") refuse("gaussian or skimage");
    **ssim_mode = memory::ssim_mode_from_string(value);
  } else if (auto* statistic = std::get_if<planner::PlaceStatistic*>(&ref)) {
    if (value != "lowest" && value != "newest" && value != "mean") refuse("lowest, newest or mean");
    **statistic = planner::place_statistic_from_string(value);
  } else {
    if (value != "true" && value != "false") refuse("true or false");
    *std::get<bool*>(ref) = value == "true";
  }
}

std::string setting_value(const TrialConfig& config, const std::string& name) {
  TrialConfig copy = config;  // the table hands out mutable references
  return format(find(name).ref(copy));
}

}  // namespace vemx::explorer
