#include "vemx/explorer/nav2_map.hpp"

#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>

#include "vemx/common/atomic_file.hpp"

namespace vemx::explorer {

namespace {

/// The shortest text that reads back as `v` exactly; "0" for either zero.
std::string number(double v) {
  if (v == 0.0) return "0";
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, end);
}

/// A plain YAML scalar where it is one, else a double-quoted one (a JSON string is a valid YAML one).
std::string yaml_string(const std::string& s) {
  bool plain = !s.empty();
  for (char c : s)
    plain &= (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-' || c == '/';
  return plain && s.front() != '-' ? s : nlohmann::json(s).dump();
}

}  // namespace

std::string nav2_pgm(const planner::OccupancyGrid& grid) {
  const int free_max = int(std::rint(kNav2FreeThresh * 100.0));
  const int occupied_min = int(std::rint(kNav2OccupiedThresh * 100.0));
  std::string out =
      "P5\n# CREATOR: vemx " + number(grid.resolution_m) + " m/pix\n" + std::to_string(grid.width) + " " + std::to_string(grid.height) + "\n255\n";
  const std::size_t header = out.size();
  out.resize(header + std::size_t(grid.width) * std::size_t(grid.height));
  for (int row = 0; row < grid.height; ++row) {
    const int y = grid.height - 1 - row;  // the image's top row is the grid's last
    for (int x = 0; x < grid.width; ++x) {
      const int v = grid.at({x, y});
      const unsigned char byte = v < 0 || v > 100 ? kPgmUnknown : v <= free_max ? kPgmFree : v >= occupied_min ? kPgmOccupied : kPgmUnknown;
      out[header + std::size_t(row) * std::size_t(grid.width) + std::size_t(x)] = char(byte);
    }
  }
  return out;
}

std::string nav2_yaml(const planner::OccupancyGrid& grid, const std::string& image) {
  return "image: " + yaml_string(image) + "\nmode: trinary\nresolution: " + number(grid.resolution_m) + "\norigin: [" + number(grid.origin.x) + ", " +
         number(grid.origin.y) + ", 0]\nnegate: 0\noccupied_thresh: " + number(kNav2OccupiedThresh) + "\nfree_thresh: " + number(kNav2FreeThresh) +
         "\n";
}

void write_nav2_map(const planner::OccupancyGrid& grid, const std::filesystem::path& pgm) {
  std::filesystem::path yaml = pgm;
  yaml.replace_extension(".yaml");
  write_file_atomically(pgm, nav2_pgm(grid));
  write_file_atomically(yaml, nav2_yaml(grid, pgm.filename().string()));
}

}  // namespace vemx::explorer
