#pragma once
// The rooms file: a building's rooms for a trial's report, as YAML, named polygons in the frame the robot's
// pose is in (the map frame with SLAM), each with an optional anomaly kind. `vemx-sim rooms` writes one for a
// shipped world; a researcher writes one for a real building.
//
//   frame: map                      # informative
//   rooms:
//     - id: kitchen
//       kind: vegetation            # optional; "none" (the default) is a plain room
//       anomalous: true             # optional; default: kind is not "none"
//       polygon: [[0, 0], [4, 0], [4, 3], [0, 3]]   # metres, an open ring of at least 3 vertices

#include <string>
#include <vector>

#include "vemx/explorer/rooms.hpp"

namespace vemx::explorer {

/// Limits on what a rooms file may hold (it comes from a client).
inline constexpr std::size_t kMaxRooms = 1000, kMaxRoomVertices = 10000;

/// The rooms of a rooms file; throws vemx::InvalidArgument (field "rooms") naming the room and what is wrong.
std::vector<RoomInfo> parse_rooms_file(const std::string& yaml_text);
/// The rooms as a rooms file that parse_rooms_file() reads back unchanged.
std::string rooms_file(const std::vector<RoomInfo>& rooms, const std::string& frame = "map");

}  // namespace vemx::explorer
