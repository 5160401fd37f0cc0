#include "vemx/memory/novelty_threshold.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace vemx::memory {

HeldOutSsim summarize_held_out(const std::vector<double>& ssim) {
  if (ssim.size() < 2) throw std::invalid_argument("held-out clips: at least 2 are needed for a standard deviation");
  double sum = 0.0;
  for (double v : ssim) {
    if (!(v >= -1.0 && v <= 1.0)) throw std::invalid_argument("held-out clips: an SSIM outside [-1, 1]");
    sum += v;
  }
  HeldOutSsim out;
  out.clips = int(ssim.size());
  out.mean = sum / double(ssim.size());
  double squares = 0.0;
  for (double v : ssim) squares += (v - out.mean) * (v - out.mean);
  out.stddev = std::sqrt(squares / double(ssim.size() - 1));
  return out;
}

double novelty_threshold(const HeldOutSsim& held_out, double std_devs) {
  // The lower bound keeps a useless model (held-out SSIM near 0) from a threshold no view can go below.
  return std::clamp(held_out.mean - std_devs * held_out.stddev, 1e-3, 1.0);
}

std::string novelty_threshold_rule(const HeldOutSsim& held_out, double std_devs) {
  std::ostringstream out;
  out << "mean - " << std_devs << " std of " << held_out.clips << " held-out clips";
  return out.str();
}

}  // namespace vemx::memory
