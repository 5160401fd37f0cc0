#pragma once
// Small world files for tests: a closed square room with optional extra YAML sections.

#include <string>

namespace vemx::test {

/// A 4 x 4 m square room (walls centred on x, y = +-2, 0.1 m thick, so inner faces at +-1.95).
inline std::string square_room_yaml(const std::string& objects = "objects: []", const std::string& actors = "actors: []") {
  return "name: square_room\n"
         "floor_surface: floor\n"
         "surfaces:\n"
         "  - {name: wall, shade: 0.78}\n"
         "  - {name: floor, shade: 0.5}\n"
         "  - {name: crate, color: [0.7, 0.5, 0.3], texture: checker}\n"
         "walls:\n"
         "  - {from: [-2, -2], to: [2, -2]}\n"
         "  - {from: [2, -2], to: [2, 2]}\n"
         "  - {from: [2, 2], to: [-2, 2]}\n"
         "  - {from: [-2, 2], to: [-2, -2]}\n"
         "rooms: []\n" +
         objects + "\n" + actors + "\n" + "spawn: [[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]\n";
}

}  // namespace vemx::test
