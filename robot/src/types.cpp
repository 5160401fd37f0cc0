#include "vemx/robot/types.hpp"

#include <cmath>
#include <numbers>

namespace vemx::robot {

double normalize_angle(double angle_rad) {
  double a = std::remainder(angle_rad, 2.0 * std::numbers::pi);  // in [-pi, pi]
  if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
  return a;
}

}  // namespace vemx::robot
