#pragma once
// Exploratory motion without a map, for drives and training data: forward with a slowly changing turn,
// turning on the spot away from anything close ahead. Seeded, so a drive is reproducible.

#include <cstdint>
#include <random>

#include "vemx/robot/robot.hpp"

namespace vemx::sim {

class Wander {
 public:
  /// `tick_s`: the period next() is called at; the turns are held for as long in seconds at any rate (at
  /// 10 Hz as many ticks as always, so the drives behind the shipped checkpoints are unchanged).
  explicit Wander(std::uint64_t seed, double tick_s = 0.1);
  robot::Twist next(const robot::Observation& observation, const robot::MotionLimits& limits);

 private:
  int ticks(int tenths) const;

  std::mt19937_64 rng_;
  double ticks_per_tenth_;
  double turn_ = 0.0, escape_turn_ = 0.0;
  int hold_ticks_ = 0, escaping_ = 0;
};

}  // namespace vemx::sim
