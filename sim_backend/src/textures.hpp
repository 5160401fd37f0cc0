#pragma once
// Procedural, seeded textures (RGBA8, square): what makes vegetation and objects look unlike a plain wall.

#include <cstdint>
#include <vector>

#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

constexpr int kTextureSize = 64;
constexpr int kNoiseTextureSize = 32;

/// kTextureSize^2 RGBA texels in [0,255], neutral grey-scale patterns modulated later by the surface colour.
std::vector<std::uint8_t> make_texture(TextureKind kind, std::uint64_t seed);
/// A fresh kNoiseTextureSize^2 frame of the noisy TV: uniform random grey levels from (seed, frame).
void make_noise_frame(std::uint64_t seed, std::uint64_t frame, std::vector<std::uint8_t>& rgba);

}  // namespace vemx::sim
