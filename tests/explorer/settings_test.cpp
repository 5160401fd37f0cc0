#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <set>
#include <string>
#include <variant>

#include "vemx/explorer/settings.hpp"
#include "vemx/fields/fields.hpp"

using namespace vemx::explorer;
namespace planner = vemx::planner;
namespace memory = vemx::memory;

TEST(TrialSettings, EveryTunableHasADottedNameAndItsDefault) {
  const auto& all = trial_settings();
  EXPECT_EQ(all.size(), 77u);
  auto find = [&](const std::string& name) {
    for (const auto& s : all)
      if (s.name == name) return s;
    return SettingInfo{};
  };
  EXPECT_EQ(find("exploration.frontier.potential_scale").default_value, "3") << "the paper's launch files";
  EXPECT_EQ(find("exploration.frontier.min_frontier_size").default_value, "0.5");
  EXPECT_EQ(find("exploration.max_recoveries").type, "int");
  EXPECT_EQ(find("exploration.return_to_start").default_value, "false");
  EXPECT_EQ(find("room_rule.dwell_s").default_value, "5");
  EXPECT_EQ(find("record").default_value, "false") << "a trial is recorded only when asked";
  const SettingInfo tick_hz = find("tick_hz");
  EXPECT_EQ(tick_hz.default_value, "10");
  EXPECT_EQ(tick_hz.unit, "Hz");
  EXPECT_EQ(tick_hz.range, "[1, 1000]");
  const SettingInfo curiosity_mode = find("curiosity.mode");
  EXPECT_EQ(curiosity_mode.default_value, "paper");
  EXPECT_EQ(curiosity_mode.type, "paper|reference");
  EXPECT_EQ(find("curiosity.place_statistic").type, "lowest|newest|mean");
  EXPECT_EQ(find("memory.ssim.mode").type, "gaussian|skimage");
  EXPECT_EQ(find("memory.copy_every_frames").default_value, "90") << "the paper's code";
  EXPECT_EQ(find("curiosity.ssim_threshold").requirement, "must be in (0, 1]");
  EXPECT_EQ(find("memory.checkpoint_threshold").default_value, "true");
  EXPECT_EQ(find("memory.commit_every_steps").default_value, "300");
  EXPECT_TRUE(find("exploration.costmap.robot_radius_m").name.empty()) << "the robot's own radius is the costmap's: not a setting";
}

TEST(TrialSettings, ValuesAreSetFromTextAndBadTextChangesNothing) {
  TrialConfig c;
  apply_setting(c, "exploration.frontier.gain_scale", "2.5");
  apply_setting(c, "exploration.max_recoveries", "9");
  apply_setting(c, "exploration.return_to_start", "true");
  EXPECT_EQ(c.exploration.frontier.gain_scale, 2.5);
  EXPECT_EQ(c.exploration.max_recoveries, 9);
  EXPECT_TRUE(c.exploration.return_to_start);
  EXPECT_EQ(setting_value(c, "exploration.frontier.gain_scale"), "2.5");
  const TrialConfig before = c;
  auto message = [&](const std::string& name, const std::string& value) {
    try {
      apply_setting(c, name, value);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("exploration.frontier.gain_scale", "2.5x"), "exploration.frontier.gain_scale: '2.5x' is not a number");
  EXPECT_EQ(message("exploration.max_recoveries", "1.5"), "exploration.max_recoveries: '1.5' is not an integer");
  EXPECT_EQ(message("exploration.return_to_start", "yes"), "exploration.return_to_start: 'yes' is not true or false");
  EXPECT_EQ(message("exploration.warp_drive", "1"),
            "exploration.warp_drive: no such trial setting (vemx-server --print-config lists them all under trial:)");
  EXPECT_EQ(message("curiosity.mode", "curious"), "curiosity.mode: 'curious' is not paper or reference");
  EXPECT_EQ(message("curiosity.place_statistic", "median"), "curiosity.place_statistic: 'median' is not lowest, newest or mean");
  EXPECT_EQ(message("memory.ssim.mode", "fast"), "memory.ssim.mode: 'fast' is not gaussian or skimage");
  EXPECT_EQ(message("exploration.costmap.robot_radius_m", "0.2"),
            "exploration.costmap.robot_radius_m: no such trial setting (vemx-server --print-config lists them all under trial:)")
      << "no setting is close: none is offered";
  EXPECT_EQ(c.exploration.frontier.gain_scale, before.exploration.frontier.gain_scale);
  EXPECT_EQ(c.exploration.max_recoveries, before.exploration.max_recoveries);
}

TEST(TrialSettings, AnUnknownNameIsAnsweredWithTheNearestNamesAndWhereToFindThemAll) {
  // It once said "no such trial setting" and nothing more, also for the name as the server's config file
  // holds it under trial:, and for minutes, which that block lists beside the settings.
  auto message = [](const std::string& name) {
    TrialConfig c;
    try {
      apply_setting(c, name, "0.1");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string all = " (vemx-server --print-config lists them all under trial:)";
  EXPECT_EQ(message("exploration.frontier.gain_scal"),
            "exploration.frontier.gain_scal: no such trial setting; did you mean exploration.frontier.gain_scale?" + all);
  EXPECT_EQ(message("exploration.frontier.gian_scale"),
            "exploration.frontier.gian_scale: no such trial setting; did you mean exploration.frontier.gain_scale?" + all)
      << "two letters swapped are one edit";
  EXPECT_EQ(message("resolution_m"), "resolution_m: no such trial setting; did you mean exploration.map.resolution_m?" + all)
      << "the last part alone";
  EXPECT_EQ(message("tickhz"), "tickhz: no such trial setting; did you mean tick_hz?" + all);
  EXPECT_EQ(message("trial.exploration.map.resolution_m"),
            "trial.exploration.map.resolution_m: no such trial setting; did you mean exploration.map.resolution_m? (settings are named without the "
            "config file's 'trial.'; vemx-server --print-config lists them all under trial:)");
  EXPECT_EQ(message("minutes"), "minutes: not a trial setting: give the trial's --minutes (StartTrial's minutes)");
  EXPECT_EQ(message("trial.minutes"), "trial.minutes: not a trial setting: give the trial's --minutes (StartTrial's minutes)");
  EXPECT_EQ(message("seed"), "seed: not a trial setting: give the trial's --seed (StartTrial's seed)");
  EXPECT_EQ(message("colour"), "colour: no such trial setting" + all) << "nothing close";
  EXPECT_EQ(unknown_setting_reason("exploration.frontier.gain_scal"), "no such trial setting; did you mean exploration.frontier.gain_scale?" + all);
}

namespace {

// Each setting's field, read through the struct: written out by hand, independently of the field lists, so
// that a list entry naming the wrong member (or a member missing from the lists) fails the tests below.
using Value = std::variant<double, int, bool, std::string>;
const std::map<std::string, std::function<Value(const TrialConfig&)>>& fields_by_hand() {
  using C = const TrialConfig&;
  static const std::map<std::string, std::function<Value(const TrialConfig&)>> by_hand = {
      {"tick_hz", [](C c) -> Value { return c.tick_hz; }},
      {"time_series_hz", [](C c) -> Value { return c.time_series_hz; }},
      {"room_rule.dwell_s", [](C c) -> Value { return c.room_rule.dwell_s; }},
      {"exploration.planner_frequency", [](C c) -> Value { return c.exploration.planner_frequency; }},
      {"exploration.map_update_frequency", [](C c) -> Value { return c.exploration.map_update_frequency; }},
      {"exploration.progress_timeout", [](C c) -> Value { return c.exploration.progress_timeout; }},
      {"exploration.progress_epsilon_m", [](C c) -> Value { return c.exploration.progress_epsilon_m; }},
      {"exploration.progress_area_m2", [](C c) -> Value { return c.exploration.progress_area_m2; }},
      {"exploration.blacklist_radius_m", [](C c) -> Value { return c.exploration.blacklist_radius_m; }},
      {"exploration.blacklist_duration_s", [](C c) -> Value { return c.exploration.blacklist_duration_s; }},
      {"exploration.goal_hysteresis", [](C c) -> Value { return c.exploration.goal_hysteresis; }},
      {"exploration.goal_match_radius_m", [](C c) -> Value { return c.exploration.goal_match_radius_m; }},
      {"exploration.goal_missing_replans", [](C c) -> Value { return c.exploration.goal_missing_replans; }},
      {"exploration.return_to_start", [](C c) -> Value { return c.exploration.return_to_start; }},
      {"exploration.initial_turn", [](C c) -> Value { return c.exploration.initial_turn; }},
      {"exploration.stall_timeout_s", [](C c) -> Value { return c.exploration.stall_timeout_s; }},
      {"exploration.stall_distance_m", [](C c) -> Value { return c.exploration.stall_distance_m; }},
      {"exploration.max_recoveries", [](C c) -> Value { return c.exploration.max_recoveries; }},
      {"exploration.max_blacklist_resets", [](C c) -> Value { return c.exploration.max_blacklist_resets; }},
      {"exploration.recovery_backoff_s", [](C c) -> Value { return c.exploration.recovery_backoff_s; }},
      {"exploration.recovery_backoff_mps", [](C c) -> Value { return c.exploration.recovery_backoff_mps; }},
      {"exploration.recovery_turn_radps", [](C c) -> Value { return c.exploration.recovery_turn_radps; }},
      {"exploration.map.resolution_m", [](C c) -> Value { return c.exploration.map.resolution_m; }},
      {"exploration.map.laser_height_m", [](C c) -> Value { return c.exploration.map.laser_height_m; }},
      {"exploration.map.band_min_m", [](C c) -> Value { return c.exploration.map.band_min_m; }},
      {"exploration.map.band_max_m", [](C c) -> Value { return c.exploration.map.band_max_m; }},
      {"exploration.map.prob_hit", [](C c) -> Value { return c.exploration.map.prob_hit; }},
      {"exploration.map.prob_miss", [](C c) -> Value { return c.exploration.map.prob_miss; }},
      {"exploration.map.clamp_min", [](C c) -> Value { return c.exploration.map.clamp_min; }},
      {"exploration.map.clamp_max", [](C c) -> Value { return c.exploration.map.clamp_max; }},
      {"exploration.costmap.safety_margin_m", [](C c) -> Value { return c.exploration.costmap.safety_margin_m; }},
      {"exploration.costmap.inflation_radius_m", [](C c) -> Value { return c.exploration.costmap.inflation_radius_m; }},
      {"exploration.costmap.cost_scaling_factor", [](C c) -> Value { return c.exploration.costmap.cost_scaling_factor; }},
      {"exploration.costmap.inflation_weight", [](C c) -> Value { return c.exploration.costmap.inflation_weight; }},
      {"exploration.frontier.potential_scale", [](C c) -> Value { return c.exploration.frontier.potential_scale; }},
      {"exploration.frontier.orientation_scale", [](C c) -> Value { return c.exploration.frontier.orientation_scale; }},
      {"exploration.frontier.gain_scale", [](C c) -> Value { return c.exploration.frontier.gain_scale; }},
      {"exploration.frontier.min_frontier_size", [](C c) -> Value { return c.exploration.frontier.min_frontier_size; }},
      {"exploration.follower.lookahead_m", [](C c) -> Value { return c.exploration.follower.lookahead_m; }},
      {"exploration.follower.goal_tolerance_m", [](C c) -> Value { return c.exploration.follower.goal_tolerance_m; }},
      {"exploration.follower.rotate_in_place_rad", [](C c) -> Value { return c.exploration.follower.rotate_in_place_rad; }},
      {"exploration.follower.angular_gain", [](C c) -> Value { return c.exploration.follower.angular_gain; }},
      {"exploration.follower.stop_distance_m", [](C c) -> Value { return c.exploration.follower.stop_distance_m; }},
      {"exploration.follower.max_turn_radps", [](C c) -> Value { return c.exploration.follower.max_turn_radps; }},
      {"memory.score.window_frames", [](C c) -> Value { return c.memory.score.window_frames; }},
      {"memory.score.lag_frames", [](C c) -> Value { return c.memory.score.lag_frames; }},
      {"memory.score.scored_frame", [](C c) -> Value { return c.memory.score.scored_frame; }},
      {"memory.score.align_px", [](C c) -> Value { return c.memory.score.align_px; }},
      {"memory.copy_every_frames", [](C c) -> Value { return c.memory.copy_every_frames; }},
      {"memory.score_every_ticks", [](C c) -> Value { return c.memory.score_every_ticks; }},
      {"memory.learn_every_clips", [](C c) -> Value { return c.memory.learn_every_clips; }},
      {"memory.forgetting_clips", [](C c) -> Value { return c.memory.forgetting_clips; }},
      {"memory.rehearsal_clips", [](C c) -> Value { return c.memory.rehearsal_clips; }},
      {"memory.rehearsal_per_step", [](C c) -> Value { return c.memory.rehearsal_per_step; }},
      {"memory.checkpoint_threshold", [](C c) -> Value { return c.memory.checkpoint_threshold; }},
      {"memory.commit_every_steps", [](C c) -> Value { return c.memory.commit_every_steps; }},
      {"curiosity.ssim_threshold", [](C c) -> Value { return c.curiosity.ssim_threshold; }},
      {"curiosity.paper_gain", [](C c) -> Value { return c.curiosity.paper_gain; }},
      {"curiosity.reference_gain", [](C c) -> Value { return c.curiosity.reference_gain; }},
      {"curiosity.view_range_m", [](C c) -> Value { return c.curiosity.view_range_m; }},
      {"curiosity.hfov_rad", [](C c) -> Value { return c.curiosity.hfov_rad; }},
      {"curiosity.view_rays", [](C c) -> Value { return c.curiosity.view_rays; }},
      {"curiosity.cell_m", [](C c) -> Value { return c.curiosity.cell_m; }},
      {"curiosity.match_radius_m", [](C c) -> Value { return c.curiosity.match_radius_m; }},
      {"curiosity.front_half_angle_rad", [](C c) -> Value { return c.curiosity.front_half_angle_rad; }},
      {"curiosity.reach_m", [](C c) -> Value { return c.curiosity.reach_m; }},
      {"curiosity.sample_lifetime_s", [](C c) -> Value { return c.curiosity.sample_lifetime_s; }},
      {"curiosity.max_bonus", [](C c) -> Value { return c.curiosity.max_bonus; }},
      {"camera_forward_m", [](C c) -> Value { return c.camera_forward_m; }},
      {"attribute_each_frame", [](C c) -> Value { return c.attribute_each_frame; }},
      {"attribute_by_direction", [](C c) -> Value { return c.attribute_by_direction; }},
      {"record", [](C c) -> Value { return c.record; }},
      // the enumerations, as their names
      {"memory.ssim.mode", [](C c) -> Value { return std::string(memory::to_string(c.memory.ssim.mode)); }},
      {"memory.score.kind", [](C c) -> Value { return std::string(vemx::fields::name_of(memory::kScoreKinds, c.memory.score.kind)); }},
      {"memory.score.feed_order", [](C c) -> Value { return std::string(vemx::fields::name_of(memory::kFeedOrders, c.memory.score.feed_order)); }},
      {"curiosity.mode", [](C c) -> Value { return std::string(planner::to_string(c.curiosity.mode)); }},
      {"curiosity.place_statistic", [](C c) -> Value { return std::string(planner::to_string(c.curiosity.place_statistic)); }},
  };
  return by_hand;
}

std::string text_of(const Value& v) {
  if (auto* d = std::get_if<double>(&v)) return vemx::fields::format_number(*d);
  if (auto* i = std::get_if<int>(&v)) return std::to_string(*i);
  if (auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return std::get<std::string>(v);
}

/// Valid values other than the default to try, as text.
std::vector<std::string> candidates(const SettingInfo& s) {
  if (s.type == "bool") return {s.default_value == "true" ? "false" : "true"};
  if (s.type.find('|') != std::string::npos) {
    std::vector<std::string> out;
    std::string rest = s.type;
    for (std::size_t bar; (bar = rest.find('|')) != std::string::npos; rest = rest.substr(bar + 1)) out.push_back(rest.substr(0, bar));
    out.push_back(rest);
    return out;
  }
  if (s.type == "int") {
    const int d = std::stoi(s.default_value);
    return {std::to_string(d + 1), std::to_string(d - 1)};
  }
  const double d = std::stod(s.default_value);
  std::vector<std::string> out;
  for (double v : {d * 1.1, d * 0.9, d + 0.01, d - 0.01, 0.3, 0.6}) out.push_back(vemx::fields::format_number(v));
  return out;
}

}  // namespace

TEST(TrialSettings, EverySettingReachesItsOwnFieldAndNoOther) {
  const auto& by_hand = fields_by_hand();
  std::set<std::string> listed;
  for (const SettingInfo& s : trial_settings()) listed.insert(s.name);
  std::set<std::string> written;
  for (const auto& [name, get] : by_hand) written.insert(name);
  ASSERT_EQ(listed, written) << "every setting of trial_settings() has a field read by hand here, and only those";

  const TrialConfig defaults;
  for (const SettingInfo& s : trial_settings()) {
    SCOPED_TRACE(s.name);
    ASSERT_EQ(text_of(by_hand.at(s.name)(defaults)), s.default_value) << "the listed default is the struct's";
    bool reached = false;
    for (const std::string& value : candidates(s)) {
      if (value == s.default_value) continue;
      TrialConfig c;
      apply_setting(c, s.name, value);
      try {
        validate(c);
      } catch (const std::invalid_argument&) {
        continue;  // out of this setting's range: try the next candidate
      }
      EXPECT_EQ(text_of(by_hand.at(s.name)(c)), value) << "the value reached the field, read through the struct";
      for (const auto& [other, get] : by_hand) {
        if (other == s.name) continue;
        EXPECT_EQ(get(c), get(defaults)) << other << " changed when " << s.name << " was set";
      }
      reached = true;
      break;
    }
    EXPECT_TRUE(reached) << "no valid value other than the default was found";
  }
}

TEST(TrialSettings, AThresholdGivenWithoutTheChoiceOverridesTheCheckpointsOwn) {
  TrialConfig c;
  EXPECT_TRUE(c.memory.checkpoint_threshold) << "by default the checkpoint's own threshold";
  apply_setting(c, "curiosity.ssim_threshold", "0.9");
  EXPECT_TRUE(c.memory.checkpoint_threshold) << "one setting reaches its own field only";
  apply_threshold_override(c, {"curiosity.ssim_threshold"});
  EXPECT_FALSE(c.memory.checkpoint_threshold);
  EXPECT_EQ(c.curiosity.ssim_threshold, 0.9);
  // Both given (as --print-config writes them): each as given, whatever the order.
  TrialConfig both;
  apply_setting(both, "memory.checkpoint_threshold", "true");
  apply_setting(both, "curiosity.ssim_threshold", "0.9");
  apply_threshold_override(both, {"curiosity.ssim_threshold", "memory.checkpoint_threshold"});
  EXPECT_TRUE(both.memory.checkpoint_threshold);
  TrialConfig other;
  apply_threshold_override(other, {"curiosity.paper_gain"});
  EXPECT_TRUE(other.memory.checkpoint_threshold) << "no other setting turns it off";
}

TEST(TrialSettings, AValueOutOfRangeIsRefusedNamingTheSetting) {
  int numbers = 0;
  for (const auto& s : vemx::fields::flatten<TrialConfig>()) {
    if (s.type != "double" && s.type != "int") continue;
    SCOPED_TRACE(s.name);
    const vemx::fields::Range& r = s.bounds;
    // Just outside the range: the open end itself, or one past a closed end; infinity where only finite is asked.
    std::string bad;
    if (r.lo != -vemx::fields::inf)
      bad = vemx::fields::format_number(r.lo_open ? r.lo : r.lo - 1);
    else if (r.hi != vemx::fields::inf)
      bad = vemx::fields::format_number(r.hi_open ? r.hi : r.hi + 1);
    else if (r.finite)
      bad = "inf";
    ASSERT_FALSE(bad.empty()) << "every number has a range";
    if (s.type == "int" && bad == "inf") continue;
    TrialConfig c;
    apply_setting(c, s.name, bad);
    try {
      validate(c);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), s.name + ": " + s.requirement);
    }
    ++numbers;
  }
  EXPECT_EQ(numbers, 66) << "77 settings, 6 bools and 5 choices among them";
}

TEST(TrialSettings, RangeMessagesNameTheSettingAsProtocolMdGivesThem) {
  auto refusal = [](const std::string& name, const std::string& value) {
    TrialConfig c;
    apply_setting(c, name, value);
    try {
      validate(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal("curiosity.ssim_threshold", "1.5"), "curiosity.ssim_threshold: must be in (0, 1]");
  EXPECT_EQ(refusal("curiosity.ssim_threshold", "1"), "accepted") << "closed at 1";
  EXPECT_EQ(refusal("curiosity.ssim_threshold", "0"), "curiosity.ssim_threshold: must be in (0, 1]") << "open at 0";
  EXPECT_EQ(refusal("curiosity.hfov_rad", "7"), "curiosity.hfov_rad: must be in (0, 2 pi) rad");
  EXPECT_EQ(refusal("curiosity.max_bonus", "-1"), "curiosity.max_bonus: must not be negative (0: no cap)");
  EXPECT_EQ(refusal("curiosity.paper_gain", "inf"), "curiosity.paper_gain: must not be negative");
  EXPECT_EQ(refusal("curiosity.view_range_m", "nan"), "curiosity.view_range_m: must be in (0, 100] m");
  EXPECT_EQ(refusal("memory.score_every_ticks", "0"), "memory.score_every_ticks: must be at least 1");
  EXPECT_EQ(refusal("memory.rehearsal_per_step", "17"), "memory.rehearsal_per_step: must be in [1, 16]");
  EXPECT_EQ(refusal("memory.commit_every_steps", "0"), "memory.commit_every_steps: must be at least 1");
  EXPECT_EQ(refusal("exploration.planner_frequency", "0"), "exploration.planner_frequency: must be in (0, 100] Hz");
  EXPECT_EQ(refusal("exploration.max_blacklist_resets", "-1"), "exploration.max_blacklist_resets: must not be negative");
  EXPECT_EQ(refusal("tick_hz", "1001"), "tick_hz: must be in [1, 1000] Hz");
  // The cross-field rules, beside the lists.
  EXPECT_EQ(refusal("time_series_hz", "11"), "time_series_hz: must be in (0, tick_hz]");
  EXPECT_EQ(refusal("exploration.map.band_max_m", "0.05"), "exploration.map.band_max_m: must exceed exploration.map.band_min_m");
  EXPECT_EQ(refusal("exploration.map.clamp_max", "0.1"), "exploration.map.clamp_max: must exceed exploration.map.clamp_min");
  EXPECT_EQ(refusal("exploration.costmap.inflation_radius_m", "0.1"), "exploration.costmap.inflation_radius_m: must be at least the robot radius");
}
