#include <gtest/gtest.h>

#include "vemx/explorer/settings.hpp"

using namespace vemx::explorer;

TEST(TrialSettings, EveryTunableHasADottedNameAndItsDefault) {
  const auto& all = trial_settings();
  EXPECT_EQ(all.size(), 65u);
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
  EXPECT_EQ(find("tick_hz").default_value, "10");
  EXPECT_EQ(find("curiosity.mode").default_value, "paper");
  EXPECT_EQ(find("curiosity.mode").type, "paper|reference");
  EXPECT_EQ(find("memory.copy_every_frames").default_value, "90") << "the paper's code";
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
  EXPECT_EQ(message("exploration.warp_drive", "1"), "exploration.warp_drive: no such trial setting");
  EXPECT_EQ(c.exploration.frontier.gain_scale, before.exploration.frontier.gain_scale);
  EXPECT_EQ(c.exploration.max_recoveries, before.exploration.max_recoveries);
}
