#include "textures.hpp"

#include <algorithm>
#include <cmath>

#include "random.hpp"

namespace vemx::sim {

namespace {

void put(std::vector<std::uint8_t>& t, int x, int y, double level) {
  const auto v = std::uint8_t(std::clamp(level, 0.0, 1.0) * 255.0 + 0.5);
  const std::size_t i = (std::size_t(y) * kTextureSize + std::size_t(x)) * 4;
  t[i] = t[i + 1] = t[i + 2] = v;
  t[i + 3] = 255;
}

/// Distance between texels on a torus, so patterns tile without seams.
double wrapped_distance(double ax, double ay, double bx, double by) {
  double dx = std::abs(ax - bx), dy = std::abs(ay - by);
  dx = std::min(dx, kTextureSize - dx);
  dy = std::min(dy, kTextureSize - dy);
  return std::hypot(dx, dy);
}

}  // namespace

std::vector<std::uint8_t> make_texture(TextureKind kind, std::uint64_t seed) {
  std::vector<std::uint8_t> t(std::size_t(kTextureSize) * kTextureSize * 4, 255);
  Rng rng(mix_seed(seed, std::uint64_t(kind)));
  const int n = kTextureSize;
  switch (kind) {
    case TextureKind::plain:
    case TextureKind::noise:
      break;
    case TextureKind::leaves: {
      // Overlapping leaf blobs of varied brightness over a dark base.
      std::vector<double> level(std::size_t(n) * n, 0.35);
      for (int k = 0; k < 90; ++k) {
        const double cx = uniform(rng, 0, n), cy = uniform(rng, 0, n), r = uniform(rng, 2.0, 5.5), v = uniform(rng, 0.6, 1.0);
        for (int y = 0; y < n; ++y)
          for (int x = 0; x < n; ++x)
            if (wrapped_distance(x, y, cx, cy) < r) level[std::size_t(y) * n + std::size_t(x)] = v;
      }
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) put(t, x, y, level[std::size_t(y) * n + std::size_t(x)] * uniform(rng, 0.85, 1.0));
      break;
    }
    case TextureKind::bark:
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const double grain = 0.5 + 0.5 * std::sin(2 * std::numbers::pi * (x * 6.0 / n) + 1.5 * std::sin(2 * std::numbers::pi * y * 2.0 / n));
          put(t, x, y, 0.45 + 0.45 * grain * uniform(rng, 0.7, 1.0));
        }
      }
      break;
    case TextureKind::checker:
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) put(t, x, y, ((x / (n / 4) + y / (n / 4)) % 2) ? 1.0 : 0.3);
      break;
    case TextureKind::stripes:
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) put(t, x, y, ((x + y) / (n / 8)) % 2 ? 1.0 : 0.25);
      break;
    case TextureKind::dots:
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const double dx = (x % (n / 4)) - n / 8.0 + 0.5, dy = (y % (n / 4)) - n / 8.0 + 0.5;
          put(t, x, y, std::hypot(dx, dy) < n / 14.0 ? 0.2 : 1.0);
        }
      }
      break;
  }
  return t;
}

void make_noise_frame(std::uint64_t seed, std::uint64_t frame, std::vector<std::uint8_t>& rgba) {
  rgba.resize(std::size_t(kNoiseTextureSize) * kNoiseTextureSize * 4);
  Rng rng(mix_seed(seed ^ 0x7E1E7E1Eull, frame));
  for (std::size_t i = 0; i < rgba.size(); i += 4) {
    const auto v = std::uint8_t(rng() >> 56);
    rgba[i] = rgba[i + 1] = rgba[i + 2] = v;
    rgba[i + 3] = 255;
  }
}

}  // namespace vemx::sim
