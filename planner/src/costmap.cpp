#include "vemx/planner/costmap.hpp"

#include <algorithm>
#include <cmath>

namespace vemx::planner {

namespace {

/// One dimension of Felzenszwalb and Huttenlocher's squared distance transform: the lower envelope of the
/// parabolas rooted at the finite samples of f. v holds the envelope's roots, z its breakpoints.
void squared_distance_1d(const std::vector<float>& f, std::vector<float>& d, std::vector<int>& v, std::vector<float>& z, int n) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  auto at = [](const auto& a, int i) -> decltype(auto) { return a[std::size_t(i)]; };
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (at(f, q) == inf) continue;
    float s = 0;
    while (k >= 0) {
      const int p = at(v, k);
      s = ((at(f, q) + float(q) * float(q)) - (at(f, p) + float(p) * float(p))) / (2.0f * float(q - p));
      if (s > at(z, k)) break;
      --k;
    }
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -inf;
    } else {
      ++k;
      v[std::size_t(k)] = q;
      z[std::size_t(k)] = s;
    }
    z[std::size_t(k) + 1] = inf;
  }
  if (k < 0) {
    std::fill(d.begin(), d.begin() + n, inf);
    return;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (at(z, k + 1) < float(q)) ++k;
    const int p = at(v, k);
    d[std::size_t(q)] = float(q - p) * float(q - p) + at(f, p);
  }
}

}  // namespace

std::vector<float> distance_transform(int width, int height, const std::vector<std::uint8_t>& is_site) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  const auto w = std::size_t(width), h = std::size_t(height);
  // Along columns the nearest site is found by a forward and a backward sweep, row by row (contiguous).
  std::vector<float> column(w * h);
  for (std::size_t y = 0; y < h; ++y)
    for (std::size_t x = 0; x < w; ++x) column[y * w + x] = is_site[y * w + x] ? 0.0f : (y > 0 ? column[(y - 1) * w + x] + 1.0f : inf);
  for (std::size_t y = h - 1; y-- > 0;)
    for (std::size_t x = 0; x < w; ++x) column[y * w + x] = std::min(column[y * w + x], column[(y + 1) * w + x] + 1.0f);
  // Along rows, the lower envelope of parabolas combines them exactly.
  std::vector<float> f(w), d(w), z(w + 1), out(w * h);
  std::vector<int> v(w);
  for (std::size_t y = 0; y < h; ++y) {
    for (std::size_t x = 0; x < w; ++x) f[x] = column[y * w + x] * column[y * w + x];
    squared_distance_1d(f, d, v, z, width);
    for (std::size_t x = 0; x < w; ++x) out[y * w + x] = std::sqrt(d[x]);
  }
  return out;
}

Costmap::Costmap(OccupancyGrid grid, const CostmapConfig& config) : grid_(std::move(grid)), config_(config) {
  std::vector<std::uint8_t> occupied(grid_.cells.size());
  for (std::size_t i = 0; i < occupied.size(); ++i) occupied[i] = grid_.cells[i] == OccupancyGrid::occupied;
  clearance_ = distance_transform(grid_.width, grid_.height, occupied);
  multiplier_.resize(clearance_.size());
  // Distances between cell centres are square roots of integers: tabulate the multiplier by squared distance.
  const double res = grid_.resolution_m;
  const double lethal = config_.robot_radius_m + config_.safety_margin_m;
  const int table_size = int(std::ceil(config_.inflation_radius_m / res * config_.inflation_radius_m / res)) + 1;
  std::vector<float> by_squared_distance(static_cast<std::size_t>(table_size));
  for (int d2 = 0; d2 < table_size; ++d2) {
    const double c = std::sqrt(double(d2)) * res;
    by_squared_distance[std::size_t(d2)] =
        c < lethal
            ? kLethal
            : (c < config_.inflation_radius_m ? float(1.0 + config_.inflation_weight * std::exp(-config_.cost_scaling_factor * (c - lethal))) : 1.0f);
  }
  for (std::size_t i = 0; i < clearance_.size(); ++i) {
    const float cells = clearance_[i];
    clearance_[i] = float(cells * res);
    if (grid_.cells[i] != OccupancyGrid::free) {
      multiplier_[i] = kLethal;
    } else {
      const double d2 = double(cells) * double(cells);
      multiplier_[i] = d2 < double(table_size) - 0.5 ? by_squared_distance[std::size_t(d2 + 0.5)] : 1.0f;
    }
  }
  for (int x = 0; x < grid_.width; ++x) multiplier_[grid_.index({x, 0})] = multiplier_[grid_.index({x, grid_.height - 1})] = kLethal;
  for (int y = 0; y < grid_.height; ++y) multiplier_[grid_.index({0, y})] = multiplier_[grid_.index({grid_.width - 1, y})] = kLethal;
}

}  // namespace vemx::planner
