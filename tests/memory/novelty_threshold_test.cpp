// The rule that gives each checkpoint its own curiosity threshold, on values worked out by hand.
#include "vemx/memory/novelty_threshold.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

using namespace vemx::memory;

TEST(NoveltyThreshold, IsTheHeldOutMeanLessTwoAndAHalfSampleStandardDeviations) {
  const HeldOutSsim h = summarize_held_out({0.90, 0.95, 1.00});
  EXPECT_EQ(h.clips, 3);
  EXPECT_NEAR(h.mean, 0.95, 1e-15);
  EXPECT_NEAR(h.stddev, 0.05, 1e-15);  // sample std: sqrt((0.05^2 + 0 + 0.05^2) / 2)
  EXPECT_EQ(kThresholdStdDevs, 2.5);
  EXPECT_NEAR(novelty_threshold(h), 0.825, 1e-15);
  EXPECT_NEAR(novelty_threshold(h, 3.0), 0.80, 1e-15);
  EXPECT_EQ(novelty_threshold_rule(h), "mean - 2.5 std of 3 held-out clips");
}

TEST(NoveltyThreshold, StaysWithinTheSettingsRange) {
  // A model that reconstructs nothing: its threshold is not at or below zero, where no view could be novel.
  EXPECT_EQ(novelty_threshold(summarize_held_out({0.0, 0.1})), 1e-3);
  EXPECT_EQ(novelty_threshold(HeldOutSsim{2, 1.0, 0.0}), 1.0);
}

TEST(NoveltyThreshold, NeedsTwoClipsAndSsimValues) {
  EXPECT_THROW(summarize_held_out({}), std::invalid_argument);
  EXPECT_THROW(summarize_held_out({0.9}), std::invalid_argument);
  EXPECT_THROW(summarize_held_out({0.9, 1.5}), std::invalid_argument);
  EXPECT_THROW(summarize_held_out({0.9, std::numeric_limits<double>::quiet_NaN()}), std::invalid_argument);
}
