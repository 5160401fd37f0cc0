// CRC-32 as MCAP uses it (the zlib/IEEE 802.3 polynomial, reflected, initial value and final xor 0xFFFFFFFF):
// chunks' uncompressed_crc, Data End's data_section_crc and the Footer's summary_crc.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace vemx::mcap::detail {

/// The byte-at-a-time table of the reflected polynomial 0xEDB88320, built at compile time.
constexpr std::array<std::uint32_t, 256> make_crc32_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
inline constexpr std::array<std::uint32_t, 256> kCrc32Table = make_crc32_table();

/// A running CRC-32: update() with each piece in order, value() at any point.
class Crc32 {
 public:
  constexpr void update(std::span<const std::uint8_t> bytes) {
    std::uint32_t c = state_;
    for (const std::uint8_t b : bytes) c = kCrc32Table[(c ^ b) & 0xFFU] ^ (c >> 8);
    state_ = c;
  }
  constexpr std::uint32_t value() const { return state_ ^ 0xFFFFFFFFU; }

 private:
  std::uint32_t state_ = 0xFFFFFFFFU;
};

inline std::uint32_t crc32(std::span<const std::uint8_t> bytes) {
  Crc32 c;
  c.update(bytes);
  return c.value();
}

// The check value every CRC-32/ISO-HDLC implementation agrees on.
static_assert([] {
  constexpr std::uint8_t digits[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  Crc32 c;
  c.update(digits);
  return c.value() == 0xCBF43926U;
}());

}  // namespace vemx::mcap::detail
