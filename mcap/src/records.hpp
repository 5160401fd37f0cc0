// MCAP's records as bytes (the spec's "Records" and "Serialization"): one put_* function per record kind for
// the writer, one parse_* per kind for the reader, over little-endian helpers. A parse_* function takes a
// record's content (after its opcode and length) and ignores bytes past the fields it knows, since the spec
// lets records grow new fields at their end.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "vemx/mcap/mcap.hpp"

namespace vemx::mcap::detail {

using Bytes = std::vector<std::uint8_t>;

/// 0x89 "MCAP" '0' "\r\n": the major version byte is '0'.
inline constexpr std::array<std::uint8_t, 8> kMagic = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

namespace op {
inline constexpr std::uint8_t kHeader = 0x01;
inline constexpr std::uint8_t kFooter = 0x02;
inline constexpr std::uint8_t kSchema = 0x03;
inline constexpr std::uint8_t kChannel = 0x04;
inline constexpr std::uint8_t kMessage = 0x05;
inline constexpr std::uint8_t kChunk = 0x06;
inline constexpr std::uint8_t kMessageIndex = 0x07;
inline constexpr std::uint8_t kChunkIndex = 0x08;
inline constexpr std::uint8_t kAttachment = 0x09;
inline constexpr std::uint8_t kAttachmentIndex = 0x0A;
inline constexpr std::uint8_t kStatistics = 0x0B;
inline constexpr std::uint8_t kMetadata = 0x0C;
inline constexpr std::uint8_t kMetadataIndex = 0x0D;
inline constexpr std::uint8_t kSummaryOffset = 0x0E;
inline constexpr std::uint8_t kDataEnd = 0x0F;
}  // namespace op

/// Every record starts with its opcode (1 byte) and its content's length (uint64).
inline constexpr std::uint64_t kRecordPrefix = 9;
/// The Footer's content: summary_start, summary_offset_start, summary_crc.
inline constexpr std::uint64_t kFooterContent = 8 + 8 + 4;
/// What a complete file ends with: the Footer record, then the magic.
inline constexpr std::uint64_t kFooterAndMagic = kRecordPrefix + kFooterContent + kMagic.size();
/// The Data End record: its content is data_section_crc alone.
inline constexpr std::uint64_t kDataEndRecord = kRecordPrefix + 4;

/// A record's kind in words, for error messages.
inline std::string record_name(std::uint8_t opcode) {
  switch (opcode) {
    case op::kHeader:
      return "header";
    case op::kFooter:
      return "footer";
    case op::kSchema:
      return "schema";
    case op::kChannel:
      return "channel";
    case op::kMessage:
      return "message";
    case op::kChunk:
      return "chunk";
    case op::kMessageIndex:
      return "message index";
    case op::kChunkIndex:
      return "chunk index";
    case op::kAttachment:
      return "attachment";
    case op::kAttachmentIndex:
      return "attachment index";
    case op::kStatistics:
      return "statistics";
    case op::kMetadata:
      return "metadata";
    case op::kMetadataIndex:
      return "metadata index";
    case op::kSummaryOffset:
      return "summary offset";
    case op::kDataEnd:
      return "data end";
    default:
      return "opcode 0x" + std::string(1, "0123456789abcdef"[opcode >> 4]) + std::string(1, "0123456789abcdef"[opcode & 15]);
  }
}

// --- writing -------------------------------------------------------------------------------------------------

/// Appends little-endian fields to a byte buffer.
class Out {
 public:
  explicit Out(Bytes& bytes) : b_(bytes) {}
  void u8(std::uint8_t v) { b_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void raw(std::span<const std::uint8_t> v) { b_.insert(b_.end(), v.begin(), v.end()); }
  /// String: uint32 byte length, then the bytes.
  void str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    b_.insert(b_.end(), s.begin(), s.end());
  }
  /// uint32 length-prefixed bytes.
  void bytes32(std::span<const std::uint8_t> v) {
    u32(static_cast<std::uint32_t>(v.size()));
    raw(v);
  }
  /// Map<string, string>: uint32 byte length of the entries, then key, value, key, value...
  void string_map(const std::map<std::string, std::string>& m) {
    const std::size_t at = begin32();
    for (const auto& [k, v] : m) {
      str(k);
      str(v);
    }
    end32(at);
  }
  /// Map<uint16, uint64>.
  void u16_u64_map(const std::map<std::uint16_t, std::uint64_t>& m) {
    const std::size_t at = begin32();
    for (const auto& [k, v] : m) {
      u16(k);
      u64(v);
    }
    end32(at);
  }
  /// Array<Tuple<Timestamp, uint64>>: uint32 byte length, then (log time, offset) pairs.
  void time_offsets(const std::vector<std::pair<std::uint64_t, std::uint64_t>>& entries) {
    u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, o] : entries) {
      u64(t);
      u64(o);
    }
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::size_t begin32() {
    u32(0);
    return b_.size();
  }
  /// Fills in the uint32 byte length in front of what was written since begin32().
  void end32(std::size_t at) {
    const auto n = static_cast<std::uint32_t>(b_.size() - at);
    for (int i = 0; i < 4; ++i) b_[at - 4 + i] = static_cast<std::uint8_t>(n >> (8 * i));
  }
  Bytes& b_;
};

/// Appends one record: its opcode, its content's length, and the content `fill(Out&)` writes.
template <typename F>
void put_record(Bytes& out, std::uint8_t opcode, F&& fill) {
  out.push_back(opcode);
  const std::size_t at = out.size();
  out.resize(at + 8);
  Out o(out);
  fill(o);
  const std::uint64_t n = out.size() - at - 8;
  for (int i = 0; i < 8; ++i) out[at + i] = static_cast<std::uint8_t>(n >> (8 * i));
}

inline void put_header(Bytes& out, std::string_view profile, std::string_view library) {
  put_record(out, op::kHeader, [&](Out& o) {
    o.str(profile);
    o.str(library);
  });
}

inline void put_schema(Bytes& out, const Schema& s) {
  put_record(out, op::kSchema, [&](Out& o) {
    o.u16(s.id);
    o.str(s.name);
    o.str(s.encoding);
    o.bytes32(s.data);
  });
}

inline void put_channel(Bytes& out, const Channel& c) {
  put_record(out, op::kChannel, [&](Out& o) {
    o.u16(c.id);
    o.u16(c.schema_id);
    o.str(c.topic);
    o.str(c.message_encoding);
    o.string_map(c.metadata);
  });
}

inline void put_message(Bytes& out, std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                        std::span<const std::uint8_t> data) {
  put_record(out, op::kMessage, [&](Out& o) {
    o.u16(channel_id);
    o.u32(sequence);
    o.u64(log_time);
    o.u64(publish_time);
    o.raw(data);  // the rest of the record: no length of its own
  });
}

/// A Chunk record's fields before its records.
struct ChunkHeader {
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::uint64_t uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;
  std::string compression;
  std::uint64_t records_size = 0;  ///< the (compressed) records' length, which follow the header
};

/// Appends a Chunk record up to its records: its length counts the records_size bytes the caller writes next.
inline void put_chunk_header(Bytes& out, const ChunkHeader& c) {
  out.push_back(op::kChunk);
  Out o(out);
  o.u64(8 + 8 + 8 + 4 + 4 + c.compression.size() + 8 + c.records_size);
  o.u64(c.message_start_time);
  o.u64(c.message_end_time);
  o.u64(c.uncompressed_size);
  o.u32(c.uncompressed_crc);
  o.str(c.compression);
  o.u64(c.records_size);
}

inline void put_message_index(Bytes& out, std::uint16_t channel_id, const std::vector<std::pair<std::uint64_t, std::uint64_t>>& entries) {
  put_record(out, op::kMessageIndex, [&](Out& o) {
    o.u16(channel_id);
    o.time_offsets(entries);
  });
}

struct ChunkIndex {
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::uint64_t chunk_start_offset = 0, chunk_length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
};

inline void put_chunk_index(Bytes& out, const ChunkIndex& c) {
  put_record(out, op::kChunkIndex, [&](Out& o) {
    o.u64(c.message_start_time);
    o.u64(c.message_end_time);
    o.u64(c.chunk_start_offset);
    o.u64(c.chunk_length);
    o.u16_u64_map(c.message_index_offsets);
    o.u64(c.message_index_length);
    o.str(c.compression);
    o.u64(c.compressed_size);
    o.u64(c.uncompressed_size);
  });
}

inline void put_metadata(Bytes& out, std::string_view name, const std::map<std::string, std::string>& values) {
  put_record(out, op::kMetadata, [&](Out& o) {
    o.str(name);
    o.string_map(values);
  });
}

struct MetadataIndex {
  std::uint64_t offset = 0, length = 0;
  std::string name;
};

inline void put_metadata_index(Bytes& out, const MetadataIndex& m) {
  put_record(out, op::kMetadataIndex, [&](Out& o) {
    o.u64(m.offset);
    o.u64(m.length);
    o.str(m.name);
  });
}

/// The Statistics record: the public Statistics and the counts it leaves out.
struct StatisticsRecord {
  Statistics s;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0;
};

inline void put_statistics(Bytes& out, const StatisticsRecord& r) {
  put_record(out, op::kStatistics, [&](Out& o) {
    o.u64(r.s.message_count);
    o.u16(r.schema_count);
    o.u32(r.channel_count);
    o.u32(r.attachment_count);
    o.u32(r.metadata_count);
    o.u32(r.s.chunk_count);
    o.u64(r.s.message_start_time);
    o.u64(r.s.message_end_time);
    o.u16_u64_map(r.s.channel_message_counts);
  });
}

inline void put_data_end(Bytes& out, std::uint32_t data_section_crc) {
  put_record(out, op::kDataEnd, [&](Out& o) { o.u32(data_section_crc); });
}

inline void put_summary_offset(Bytes& out, std::uint8_t group_opcode, std::uint64_t group_start, std::uint64_t group_length) {
  put_record(out, op::kSummaryOffset, [&](Out& o) {
    o.u8(group_opcode);
    o.u64(group_start);
    o.u64(group_length);
  });
}

struct Footer {
  std::uint64_t summary_start = 0, summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};

/// Appends the Footer up to summary_offset_start: the summary CRC covers these bytes and not itself.
inline void put_footer_without_crc(Bytes& out, std::uint64_t summary_start, std::uint64_t summary_offset_start) {
  out.push_back(op::kFooter);
  Out o(out);
  o.u64(kFooterContent);
  o.u64(summary_start);
  o.u64(summary_offset_start);
}

// --- reading -------------------------------------------------------------------------------------------------

/// A field that runs past the end of its record; the reader says which record.
class ShortRecord : public std::runtime_error {
 public:
  using runtime_error::runtime_error;
};

/// Reads little-endian fields off a record's content, never past its end.
class In {
 public:
  explicit In(std::span<const std::uint8_t> bytes) : b_(bytes) {}
  std::uint8_t u8() { return take(1)[0]; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::string str() {
    const auto s = take(u32());
    return {s.begin(), s.end()};
  }
  Bytes bytes32() {
    const auto s = take(u32());
    return {s.begin(), s.end()};
  }
  std::map<std::string, std::string> string_map() {
    In entries(take(u32()));
    std::map<std::string, std::string> m;
    while (entries.remaining() > 0) {
      std::string k = entries.str();
      m[std::move(k)] = entries.str();
    }
    return m;
  }
  std::map<std::uint16_t, std::uint64_t> u16_u64_map() {
    In entries(take(u32()));
    std::map<std::uint16_t, std::uint64_t> m;
    while (entries.remaining() > 0) {
      const std::uint16_t k = entries.u16();
      m[k] = entries.u64();
    }
    return m;
  }
  /// The rest of the content.
  std::span<const std::uint8_t> rest() { return take(remaining()); }
  std::span<const std::uint8_t> take(std::uint64_t n) {
    if (n > remaining()) {
      throw ShortRecord("a field of " + std::to_string(n) + " bytes runs past the record's end (" + std::to_string(remaining()) + " bytes left)");
    }
    const auto s = b_.subspan(at_, static_cast<std::size_t>(n));
    at_ += static_cast<std::size_t>(n);
    return s;
  }
  std::uint64_t remaining() const { return b_.size() - at_; }
  std::uint64_t position() const { return at_; }

 private:
  std::uint64_t le(int n) {
    const auto s = take(static_cast<std::uint64_t>(n));
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | s[static_cast<std::size_t>(i)];
    return v;
  }
  std::span<const std::uint8_t> b_;
  std::size_t at_ = 0;
};

inline std::uint64_t read_u64(std::span<const std::uint8_t> b) { return In(b).u64(); }

struct Header {
  std::string profile, library;
};

inline Header parse_header(std::span<const std::uint8_t> content) {
  In in(content);
  Header h;
  h.profile = in.str();
  h.library = in.str();
  return h;
}

inline Schema parse_schema(std::span<const std::uint8_t> content) {
  In in(content);
  Schema s;
  s.id = in.u16();
  s.name = in.str();
  s.encoding = in.str();
  s.data = in.bytes32();
  return s;
}

inline Channel parse_channel(std::span<const std::uint8_t> content) {
  In in(content);
  Channel c;
  c.id = in.u16();
  c.schema_id = in.u16();
  c.topic = in.str();
  c.message_encoding = in.str();
  c.metadata = in.string_map();
  return c;
}

/// A Message record's fields before its data.
inline constexpr std::uint64_t kMessageFields = 2 + 4 + 8 + 8;

inline Message parse_message(std::span<const std::uint8_t> content) {
  In in(content);
  Message m;
  m.channel_id = in.u16();
  m.sequence = in.u32();
  m.log_time_ns = in.u64();
  m.publish_time_ns = in.u64();
  const auto data = in.rest();
  m.data.assign(data.begin(), data.end());
  return m;
}

/// The chunk's header fields; `records` is set to the records' bytes inside `content`.
inline ChunkHeader parse_chunk_header(std::span<const std::uint8_t> content, std::span<const std::uint8_t>* records = nullptr) {
  In in(content);
  ChunkHeader c;
  c.message_start_time = in.u64();
  c.message_end_time = in.u64();
  c.uncompressed_size = in.u64();
  c.uncompressed_crc = in.u32();
  c.compression = in.str();
  c.records_size = in.u64();
  if (records != nullptr) *records = in.take(c.records_size);
  return c;
}

/// A chunk's header fields are at most this long when its compression string is short (as every known one is):
/// enough to read the header of a chunk without reading its records.
inline constexpr std::uint64_t kChunkHeaderPeek = 8 + 8 + 8 + 4 + 4 + 64 + 8;

inline ChunkIndex parse_chunk_index(std::span<const std::uint8_t> content) {
  In in(content);
  ChunkIndex c;
  c.message_start_time = in.u64();
  c.message_end_time = in.u64();
  c.chunk_start_offset = in.u64();
  c.chunk_length = in.u64();
  c.message_index_offsets = in.u16_u64_map();
  c.message_index_length = in.u64();
  c.compression = in.str();
  c.compressed_size = in.u64();
  c.uncompressed_size = in.u64();
  return c;
}

inline std::pair<std::string, std::map<std::string, std::string>> parse_metadata(std::span<const std::uint8_t> content) {
  In in(content);
  std::string name = in.str();
  return {std::move(name), in.string_map()};
}

inline MetadataIndex parse_metadata_index(std::span<const std::uint8_t> content) {
  In in(content);
  MetadataIndex m;
  m.offset = in.u64();
  m.length = in.u64();
  m.name = in.str();
  return m;
}

inline StatisticsRecord parse_statistics(std::span<const std::uint8_t> content) {
  In in(content);
  StatisticsRecord r;
  r.s.message_count = in.u64();
  r.schema_count = in.u16();
  r.channel_count = in.u32();
  r.attachment_count = in.u32();
  r.metadata_count = in.u32();
  r.s.chunk_count = in.u32();
  r.s.message_start_time = in.u64();
  r.s.message_end_time = in.u64();
  r.s.channel_message_counts = in.u16_u64_map();
  return r;
}

inline Footer parse_footer(std::span<const std::uint8_t> content) {
  In in(content);
  Footer f;
  f.summary_start = in.u64();
  f.summary_offset_start = in.u64();
  f.summary_crc = in.u32();
  return f;
}

}  // namespace vemx::mcap::detail
