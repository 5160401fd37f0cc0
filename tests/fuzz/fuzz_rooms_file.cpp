// libFuzzer target: the rooms-file parser (a ROS 2 trial's rooms, YAML). Invariants: a text is rooms or a
// std::exception; rooms written back by rooms_file() parse to the same rooms.
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>

#include "vemx/explorer/rooms_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<vemx::explorer::RoomInfo> rooms;
  try {
    rooms = vemx::explorer::parse_rooms_file(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const std::exception&) {
    return 0;
  }
  const std::string written = vemx::explorer::rooms_file(rooms);
  if (vemx::explorer::rooms_file(vemx::explorer::parse_rooms_file(written)) != written) std::abort();
  return 0;
}
