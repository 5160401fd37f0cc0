// libFuzzer target: the map's run-length decoder (MapSnapshot.cells_rle, PROTOCOL.md §6.5). The first two
// bytes give the cell count. Invariants: it returns exactly that many cells or refuses with
// std::invalid_argument, and what it returns encodes back to runs that decode to the same cells.
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

#include "vemx/proto/frame.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t count = std::size_t(data[0]) << 8 | data[1];
  const std::string_view rle(reinterpret_cast<const char*>(data) + 2, size - 2);
  std::vector<std::int8_t> cells;
  try {
    cells = vemx::proto::decode_cells_rle(rle, count);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  if (cells.size() != count) std::abort();
  if (vemx::proto::decode_cells_rle(vemx::proto::encode_cells_rle(cells), count) != cells) std::abort();
  return 0;
}
