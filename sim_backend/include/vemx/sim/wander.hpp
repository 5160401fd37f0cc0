#pragma once
// Exploratory motion without a map, for drives and training data: forward with a slowly changing turn,
// turning on the spot away from anything close ahead. Seeded, so a drive is reproducible.

#include <cstdint>
#include <random>

#include "vemx/robot/robot.hpp"

namespace vemx::sim {

class Wander {
 public:
  explicit Wander(std::uint64_t seed) : rng_(seed) {}
  robot::Twist next(const robot::Observation& observation, const robot::MotionLimits& limits);

 private:
  std::mt19937_64 rng_;
  double turn_ = 0.0, escape_turn_ = 0.0;
  int hold_ticks_ = 0, escaping_ = 0;
};

}  // namespace vemx::sim
