#pragma once
// Small planar geometry helpers shared by world validation, physics set-up and rendering.

#include <algorithm>
#include <cmath>
#include <vector>

#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

inline Vec2 add(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 sub(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 scale(Vec2 a, double s) { return {a.x * s, a.y * s}; }
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double distance(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }
inline Vec2 normalized(Vec2 a) {
  const double n = std::hypot(a.x, a.y);
  return n > 0 ? Vec2{a.x / n, a.y / n} : Vec2{1, 0};
}
inline Vec2 rotate(Vec2 a, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * a.x - s * a.y, s * a.x + c * a.y};
}

inline double polygon_area(const std::vector<Vec2>& ring) {
  double twice = 0.0;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) twice += cross(ring[j], ring[i]);
  return twice / 2.0;
}

inline double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = sub(b, a);
  const double len2 = dot(ab, ab);
  const double t = len2 > 0 ? std::clamp(dot(sub(p, a), ab) / len2, 0.0, 1.0) : 0.0;
  return distance(p, add(a, scale(ab, t)));
}

inline bool segments_cross(Vec2 p, Vec2 q, Vec2 a, Vec2 b) {
  const double d1 = cross(sub(q, p), sub(a, p)), d2 = cross(sub(q, p), sub(b, p));
  const double d3 = cross(sub(b, a), sub(p, a)), d4 = cross(sub(b, a), sub(q, a));
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 && d4 != 0;
}

inline double segment_segment_distance(Vec2 p, Vec2 q, Vec2 a, Vec2 b) {
  if (segments_cross(p, q, a, b)) return 0.0;
  return std::min(
      {point_segment_distance(p, a, b), point_segment_distance(q, a, b), point_segment_distance(a, p, q), point_segment_distance(b, p, q)});
}

/// Whether a disc of `radius_m` swept from p to q touches the wall (treated as a capsule of its thickness).
inline bool segment_hits_wall(Vec2 p, Vec2 q, const Wall& wall, double radius_m) {
  return segment_segment_distance(p, q, wall.from, wall.to) < wall.thickness_m / 2.0 + radius_m;
}

inline double distance_to_ring(Vec2 p, const std::vector<Vec2>& ring) {
  double best = 1e300;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) best = std::min(best, point_segment_distance(p, ring[j], ring[i]));
  return best;
}

}  // namespace vemx::sim
