// libFuzzer target: the world-file parser (YAML, sim_backend/worlds). Invariant: a text is a world or is
// refused with a std::exception naming what is wrong; never a crash, a hang or undefined behaviour.
#include <cstdint>
#include <exception>
#include <string>

#include "vemx/sim_backend/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const vemx::sim::World world = vemx::sim::parse_world(std::string(reinterpret_cast<const char*>(data), size), "fuzz");
    (void)world;
  } catch (const std::exception&) {
  }
  return 0;
}
