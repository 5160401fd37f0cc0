#pragma once
// The world files under sim_backend/worlds/, embedded at build time so that a binary needs no data files.

#include <span>
#include <string_view>

namespace vemx::sim {

struct ShippedWorld {
  std::string_view name;
  std::string_view yaml;
};

std::span<const ShippedWorld> shipped_worlds();

}  // namespace vemx::sim
