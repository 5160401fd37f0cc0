#include "vemx/sim_backend/wander.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "random.hpp"

namespace vemx::sim {

Wander::Wander(std::uint64_t seed, double tick_s) : rng_(seed), ticks_per_tenth_(0.1 / tick_s) {
  if (!(tick_s > 0.0 && tick_s <= 1.0)) throw std::invalid_argument("tick_s: must be in (0, 1] s");
}

int Wander::ticks(int tenths) const { return std::max(1, int(std::lround(tenths * ticks_per_tenth_))); }

robot::Twist Wander::next(const robot::Observation& obs, const robot::MotionLimits& limits) {
  const auto& scan = obs.scan;
  double front = 1e9, left = 0, right = 0;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double a = robot::normalize_angle(scan.angle_of(i));
    const float raw = scan.ranges_m[i];
    const double r = std::isinf(raw) ? (raw > 0 ? scan.range_max_m : 0.0) : double(raw);
    if (std::abs(a) < 0.6) front = std::min(front, r);
    if (a > 0.3 && a < 1.6) left += r;
    if (a < -0.3 && a > -1.6) right += r;
  }
  if (--hold_ticks_ <= 0) {
    turn_ = uniform(rng_, -0.8, 0.8);
    hold_ticks_ = ticks(10 + int(rng_() % 21));
  }
  if (front < 0.45 || escaping_ > 0) {
    if (escaping_ <= 0) {
      escaping_ = ticks(12);
      escape_turn_ = left >= right ? 1.5 : -1.5;
    }
    --escaping_;
    return {0.0, escape_turn_};
  }
  return {limits.max_linear_mps, turn_};
}

}  // namespace vemx::sim
