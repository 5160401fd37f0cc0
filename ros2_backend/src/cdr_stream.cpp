#include "cdr_stream.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstring>
#include <string>

namespace vemx::ros2::cdr {

struct Encoder::Stream {
  dds_ostreamLE_t os;
  Stream() { dds_ostreamLE_init(&os, 1 << 20, CDR_ENC_VERSION_1); }
  ~Stream() { dds_ostreamLE_fini(&os); }
};

// A megabyte each from the start (a map of 1000 x 1000 cells): buffers grown step by step as the map grows
// fragment the heap (mcap/src/writer.cpp says how much).
Encoder::Encoder() : stream_(std::make_unique<Stream>()) { bytes_.reserve(1 << 20); }
Encoder::~Encoder() = default;

std::span<const std::uint8_t> Encoder::encode(const dds_topic_descriptor_t& type, const void* sample) {
  dds_ostreamLE_t& os = stream_->os;
  os.x.m_index = 0;  // the payload from the start: CDR aligns relative to it; the buffer stays
  dds_stream_writeLE(&os, static_cast<const char*>(sample), type.m_ops);
  bytes_.resize(4 + os.x.m_index);
  bytes_[0] = 0x00;
  bytes_[1] = 0x01;  // CDR_LE, no options
  bytes_[2] = bytes_[3] = 0x00;
  if (os.x.m_index > 0) std::memcpy(bytes_.data() + 4, os.x.m_buffer, os.x.m_index);
  return bytes_;
}

std::vector<std::uint8_t> encode(const dds_topic_descriptor_t& type, const void* sample) {
  Encoder encoder;
  const std::span<const std::uint8_t> bytes = encoder.encode(type, sample);
  return {bytes.begin(), bytes.end()};
}

void* decode(const dds_topic_descriptor_t& type, std::span<const std::uint8_t> bytes) {
  // 00 00: CDR_BE, 00 01: CDR_LE; XCDR2's identifiers (00 06 ...) are what no ROS 2 peer sends.
  if (bytes.size() < 4 || bytes[0] != 0x00 || bytes[1] > 0x01)
    throw CdrError(std::string("not a plain CDR (CDR_LE or CDR_BE) encapsulation of ") + type.m_typename);
  if (bytes.size() - 4 > UINT32_MAX) throw CdrError(std::string("a ") + type.m_typename + " of over 4 GiB");
  const bool big_endian = bytes[1] == 0x00;
  // The normaliser byte-swaps in place and checks every length against the size: a copy of our own.
  std::vector<char> payload(bytes.begin() + 4, bytes.end());
  std::uint32_t read = 0;
  const bool swap = big_endian == (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  if (dds_stream_normalize_data(payload.data(), &read, std::uint32_t(payload.size()), swap, CDR_ENC_VERSION_1, type.m_ops) == nullptr)
    throw CdrError(std::to_string(bytes.size()) + " bytes that are not a " + type.m_typename);
  void* sample = dds_alloc(type.m_size);
  dds_istream_t is;
  dds_istream_init(&is, read, payload.data(), CDR_ENC_VERSION_1);
  dds_stream_read(&is, static_cast<char*>(sample), type.m_ops);
  dds_istream_fini(&is);
  return sample;
}

void free_decoded(const dds_topic_descriptor_t& type, void* sample) { dds_sample_free(sample, &type, DDS_FREE_ALL); }

}  // namespace vemx::ros2::cdr
