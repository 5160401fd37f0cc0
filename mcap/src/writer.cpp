// The MCAP writer: records are built in memory (the open chunk's uncompressed records) and reach the file a
// whole chunk at a time, each followed by its Message Index records and a flush, so that the file on disk
// always ends at a record boundary between writes.
#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "crc32.hpp"
#include "records.hpp"
#include "vemx/mcap/mcap.hpp"

namespace vemx::mcap {

using detail::Bytes;

struct Writer::Impl {
  std::string path;
  WriterOptions options;
  std::FILE* file = nullptr;
  bool closed = false;
  std::uint64_t offset = 0;   // bytes written to the file
  detail::Crc32 data_crc;     // of every byte from the start of the file: Data End's data_section_crc
  ZSTD_CCtx* zstd = nullptr;  // reused for every chunk

  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::set<std::uint16_t> schemas_written, channels_written;  // already in some chunk (or the data section)
  std::map<std::uint16_t, std::uint32_t> next_sequence;
  Statistics stats;
  std::uint32_t metadata_count = 0;
  // The summary's Chunk Index records, serialized as each chunk is written: one buffer that only grows, rather
  // than a record with its map and strings per chunk kept all recording long (such small long-lived
  // allocations among a trial's large short-lived ones fragment the heap).
  Bytes chunk_index_records;
  std::vector<detail::MetadataIndex> metadata_indexes;

  // The open chunk: its uncompressed records, log-time range, and per channel (log time, offset in records).
  Bytes chunk;
  Bytes compressed;  // the chunk compressed: a buffer kept from chunk to chunk, as the chunk's own is
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::size_t chunk_messages = 0;
  // By channel id: (log time, offset in records) of the open chunk's messages; emptied, not freed, per chunk.
  std::vector<std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_entries;
  Bytes scratch;  // a chunk's header and message indexes, kept from chunk to chunk

  [[noreturn]] void fail(const std::string& what) const { throw McapError(path + ": " + what); }
  [[noreturn]] void fail_errno(const std::string& what) const { fail(what + ": " + std::strerror(errno)); }

  /// Appends bytes to the file, counting them into the offset and the data section's CRC.
  void emit(std::span<const std::uint8_t> bytes) {
    if (bytes.empty()) return;
    if (std::fwrite(bytes.data(), 1, bytes.size(), file) != bytes.size()) fail_errno("cannot write");
    data_crc.update(bytes);
    offset += bytes.size();
  }
  void flush() {
    if (std::fflush(file) != 0) fail_errno("cannot write");
  }

  /// The Schema and Channel records a message on `channel_id` needs, into the open chunk, once per file.
  void introduce(std::uint16_t channel_id) {
    const Channel& c = channels.at(channel_id);
    if (c.schema_id != 0 && schemas_written.insert(c.schema_id).second) detail::put_schema(chunk, schemas.at(c.schema_id));
    if (channels_written.insert(channel_id).second) detail::put_channel(chunk, c);
  }

  /// The open chunk's records compressed as the options say (into `compressed`, kept from chunk to chunk);
  /// `compression` gets the Chunk's string for it.
  const Bytes& compress(std::string& compression) {
    Bytes& out = compressed;
    switch (options.compression) {
      case Compression::none:
        compression = "";
        return chunk;
      case Compression::zstd: {
        compression = "zstd";
        out.resize(ZSTD_compressBound(chunk.size()));
        const std::size_t n = ZSTD_compressCCtx(zstd, out.data(), out.size(), chunk.data(), chunk.size(), options.zstd_level);
        if (ZSTD_isError(n) != 0U) fail(std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
        out.resize(n);
        return out;
      }
      case Compression::lz4: {
        compression = "lz4";
        LZ4F_preferences_t prefs{};
        prefs.frameInfo.contentSize = chunk.size();  // lets readers check the size before decompressing
        out.resize(LZ4F_compressFrameBound(chunk.size(), &prefs));
        const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), chunk.data(), chunk.size(), &prefs);
        if (LZ4F_isError(n) != 0U) fail(std::string("lz4 compression failed: ") + LZ4F_getErrorName(n));
        out.resize(n);
        return out;
      }
    }
    fail("unknown compression");
  }

  /// Writes the open chunk, then one Message Index record per channel in it, and flushes: from here on the
  /// chunk survives the process.
  void finish_chunk() {
    if (chunk.empty()) return;
    detail::ChunkHeader header;
    header.message_start_time = chunk_start;
    header.message_end_time = chunk_end;
    header.uncompressed_size = chunk.size();
    header.uncompressed_crc = detail::crc32(chunk);
    const Bytes& records = compress(header.compression);
    header.records_size = records.size();

    detail::ChunkIndex index;
    index.message_start_time = chunk_start;
    index.message_end_time = chunk_end;
    index.chunk_start_offset = offset;
    index.compression = header.compression;
    index.compressed_size = records.size();
    index.uncompressed_size = chunk.size();

    scratch.clear();
    detail::put_chunk_header(scratch, header);
    emit(scratch);
    emit(records);
    index.chunk_length = offset - index.chunk_start_offset;

    scratch.clear();
    const std::uint64_t indexes_start = offset;
    for (std::size_t channel_id = 0; channel_id < chunk_index_entries.size(); ++channel_id) {
      auto& entries = chunk_index_entries[channel_id];
      if (entries.empty()) continue;
      index.message_index_offsets[static_cast<std::uint16_t>(channel_id)] = indexes_start + scratch.size();
      detail::put_message_index(scratch, static_cast<std::uint16_t>(channel_id), entries);
      entries.clear();
    }
    emit(scratch);
    index.message_index_length = scratch.size();
    flush();

    detail::put_chunk_index(chunk_index_records, index);
    ++stats.chunk_count;
    chunk.clear();
    chunk_messages = 0;
  }

  /// Appends one group of summary records, remembering where it lies for its Summary Offset record.
  void summary_group(Bytes& summary, std::uint64_t summary_start, std::uint8_t opcode, const std::function<void(Bytes&)>& put,
                     std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>>& groups) {
    const std::size_t before = summary.size();
    put(summary);
    if (summary.size() > before) groups.emplace_back(opcode, summary_start + before, summary.size() - before);
  }

  void close() {
    finish_chunk();
    // Schemas and channels no message used: into the data section, so that the summary only repeats records.
    Bytes rest;
    for (const auto& [id, s] : schemas)
      if (schemas_written.insert(id).second) detail::put_schema(rest, s);
    for (const auto& [id, c] : channels)
      if (channels_written.insert(id).second) detail::put_channel(rest, c);
    emit(rest);

    Bytes data_end;
    detail::put_data_end(data_end, data_crc.value());
    emit(data_end);

    const std::uint64_t summary_start = offset;
    Bytes summary;
    std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
    summary_group(
        summary, summary_start, detail::op::kSchema,
        [&](Bytes& b) {
      for (const auto& [id, s] : schemas) detail::put_schema(b, s);
        },
        groups);
    summary_group(
        summary, summary_start, detail::op::kChannel,
        [&](Bytes& b) {
      for (const auto& [id, c] : channels) detail::put_channel(b, c);
        },
        groups);
    summary_group(
        summary, summary_start, detail::op::kStatistics,
        [&](Bytes& b) {
      detail::StatisticsRecord r;
      r.s = stats;
      r.schema_count = static_cast<std::uint16_t>(schemas.size());
      r.channel_count = static_cast<std::uint32_t>(channels.size());
      r.metadata_count = metadata_count;
      detail::put_statistics(b, r);
        },
        groups);
    summary_group(
        summary, summary_start, detail::op::kChunkIndex, [&](Bytes& b) { b.insert(b.end(), chunk_index_records.begin(), chunk_index_records.end()); },
        groups);
    summary_group(
        summary, summary_start, detail::op::kMetadataIndex,
        [&](Bytes& b) {
      for (const auto& m : metadata_indexes) detail::put_metadata_index(b, m);
        },
        groups);

    const std::uint64_t summary_offset_start = summary_start + summary.size();
    for (const auto& [opcode, start, length] : groups) detail::put_summary_offset(summary, opcode, start, length);

    // The summary CRC covers the summary, the summary offsets and the Footer up to its summary_offset_start.
    detail::put_footer_without_crc(summary, summary_start, summary_offset_start);
    const std::uint32_t summary_crc = detail::crc32(summary);
    detail::Out(summary).u32(summary_crc);
    detail::Out(summary).raw(detail::kMagic);
    emit(summary);

    flush();
    std::FILE* f = std::exchange(file, nullptr);
    if (std::fclose(f) != 0) fail_errno("cannot close");
  }

  ~Impl() {
    if (file != nullptr) std::fclose(file);
    ZSTD_freeCCtx(zstd);
  }
};

Writer::Writer(const std::string& path, WriterOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = path;
  w.options = std::move(options);
  if (w.options.compression == Compression::zstd) {
    w.zstd = ZSTD_createCCtx();
    if (w.zstd == nullptr) w.fail("cannot create a zstd context");
  }
  // The buffers that last the file's life, at their full size from the start: grown step by step while a
  // trial's model churns through large blocks, they left the main heap at 2 GB in half the recorded
  // trials (87 MB live; glibc under configure_torch_runtime's settings keeps what is freed). Reserved, none.
  w.chunk.reserve(2 * w.options.chunk_size_bytes);
  w.compressed.reserve(2 * w.options.chunk_size_bytes + (1 << 16));
  w.chunk_index_records.reserve(1 << 16);
  w.file = std::fopen(path.c_str(), "wb");
  if (w.file == nullptr) w.fail_errno("cannot create");
  Bytes start(detail::kMagic.begin(), detail::kMagic.end());
  detail::put_header(start, w.options.profile, w.options.library);
  w.emit(start);
  w.flush();
}

Writer::~Writer() {
  if (impl_ == nullptr || impl_->closed) return;
  try {
    close();
  } catch (...) {  // NOLINT(bugprone-empty-catch): a destructor must not throw; close() reports failures
  }
}

Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&& other) noexcept {
  if (this != &other) {
    Writer discard(std::move(*this));  // closes what this held
    impl_ = std::move(other.impl_);
  }
  return *this;
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, std::span<const std::uint8_t> data) {
  Impl& w = *impl_;
  if (w.closed) w.fail("add_schema after close()");
  if (w.schemas.size() >= std::numeric_limits<std::uint16_t>::max()) w.fail("too many schemas (ids are 16 bits)");
  const auto id = static_cast<std::uint16_t>(w.schemas.size() + 1);
  w.schemas[id] = Schema{id, name, encoding, {data.begin(), data.end()}};
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  Impl& w = *impl_;
  if (w.closed) w.fail("add_channel after close()");
  if (schema_id != 0 && !w.schemas.contains(schema_id)) w.fail("channel " + topic + ": unknown schema id " + std::to_string(schema_id));
  if (w.channels.size() > std::numeric_limits<std::uint16_t>::max()) w.fail("too many channels (ids are 16 bits)");
  const auto id = static_cast<std::uint16_t>(w.channels.size());
  w.channels[id] = Channel{id, schema_id, topic, message_encoding, metadata};
  return id;
}

void Writer::add_metadata(const std::string& name, const std::map<std::string, std::string>& values) {
  Impl& w = *impl_;
  if (w.closed) w.fail("add_metadata after close()");
  Bytes record;
  detail::put_metadata(record, name, values);
  w.metadata_indexes.push_back({w.offset, record.size(), name});
  w.emit(record);
  w.flush();
  ++w.metadata_count;
}

void Writer::write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns, std::span<const std::uint8_t> data) {
  Impl& w = *impl_;
  if (w.closed) w.fail("write after close()");
  if (!w.channels.contains(channel_id)) w.fail("write: unknown channel id " + std::to_string(channel_id));
  w.introduce(channel_id);
  const std::uint32_t sequence = w.next_sequence[channel_id]++;
  if (w.chunk_index_entries.size() <= channel_id) w.chunk_index_entries.resize(std::size_t(channel_id) + 1);
  w.chunk_index_entries[channel_id].emplace_back(log_time_ns, w.chunk.size());
  detail::put_message(w.chunk, channel_id, sequence, log_time_ns, publish_time_ns, data);

  w.chunk_start = w.chunk_messages == 0 ? log_time_ns : std::min(w.chunk_start, log_time_ns);
  w.chunk_end = w.chunk_messages == 0 ? log_time_ns : std::max(w.chunk_end, log_time_ns);
  ++w.chunk_messages;
  Statistics& s = w.stats;
  s.message_start_time = s.message_count == 0 ? log_time_ns : std::min(s.message_start_time, log_time_ns);
  s.message_end_time = s.message_count == 0 ? log_time_ns : std::max(s.message_end_time, log_time_ns);
  ++s.message_count;
  ++s.channel_message_counts[channel_id];

  if (w.chunk.size() >= w.options.chunk_size_bytes || w.chunk_end - w.chunk_start >= w.options.chunk_duration_ns) w.finish_chunk();
}

void Writer::close() {
  Impl& w = *impl_;
  if (w.closed) return;
  w.closed = true;  // also after a failure: the file is what it is, and the destructor must not try again
  w.close();
}

std::uint64_t Writer::bytes_written() const { return impl_->offset; }
const Statistics& Writer::statistics() const { return impl_->stats; }

}  // namespace vemx::mcap
