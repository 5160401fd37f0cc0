#pragma once
// Each checkpoint's own curiosity threshold: below it a view is novel. One rule for every architecture,
// from the model's SSIM on held-out clips of the world it learned (the baseline world's held-out drive):
// their mean less a number of standard deviations. A model whose familiar views score 0.97 and one whose
// familiar views score 0.81 each get a threshold just below what is familiar to it.

#include <string>
#include <vector>

namespace vemx::memory {

/// The SSIM a model gives held-out clips: how many, their mean and sample standard deviation.
struct HeldOutSsim {
  int clips = 0;
  double mean = 0.0;
  double stddev = 0.0;
};
/// Throws std::invalid_argument for fewer than two values or one that is not in [-1, 1].
HeldOutSsim summarize_held_out(const std::vector<double>& ssim);

/// Standard deviations below the held-out mean (chosen on the tuning seeds 101-110, DESIGN.md §4).
inline constexpr double kThresholdStdDevs = 2.5;

/// mean - std_devs * stddev, kept within (0, 1].
double novelty_threshold(const HeldOutSsim& held_out, double std_devs = kThresholdStdDevs);
/// The rule in words, for a manifest: "mean - 2.5 std of 40 held-out clips".
std::string novelty_threshold_rule(const HeldOutSsim& held_out, double std_devs = kThresholdStdDevs);

}  // namespace vemx::memory
