// The MCAP reader. A complete file is found by its end: the Footer and the trailing magic, then the summary
// the Footer points at. With Chunk Index records, messages are read chunk by chunk through them; without
// (messages outside chunks, no summary, or a file cut short) the data section is scanned record by record.
// Either way the file is read with pread at the offsets needed, never whole.
#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <queue>
#include <tuple>
#include <type_traits>
#include <utility>

#include "crc32.hpp"
#include "records.hpp"
#include "vemx/mcap/mcap.hpp"

namespace vemx::mcap {

using detail::Bytes;

namespace {

/// A chunk's records are taken to be at most this large: a bigger uncompressed_size is a corrupt field, not a
/// buffer to allocate.
constexpr std::uint64_t kMaxChunkRecords = std::uint64_t{1} << 32;

std::string hex32(std::uint32_t v) {
  char s[11];
  std::snprintf(s, sizeof s, "0x%08x", v);
  return s;
}

/// The file, read at any offset (pread: the Reader's const methods read too).
class File {
 public:
  explicit File(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw McapError(path + ": cannot open: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      const int e = errno;
      ::close(fd_);
      throw McapError(path + ": cannot stat: " + std::strerror(e));
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
  }
  ~File() {
    if (fd_ >= 0) ::close(fd_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  std::uint64_t size() const { return size_; }

  /// Exactly n bytes at offset (the caller has checked they lie inside the file).
  Bytes read(std::uint64_t offset, std::uint64_t n) const {
    Bytes out(static_cast<std::size_t>(n));
    std::size_t done = 0;
    while (done < out.size()) {
      const ssize_t got = ::pread(fd_, out.data() + done, out.size() - done, static_cast<off_t>(offset + done));
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) throw McapError(path_ + ": cannot read at byte " + std::to_string(offset + done) + ": " + std::strerror(errno));
      if (got == 0) throw McapError(path_ + ": ends at byte " + std::to_string(offset + done) + " while being read (did it shrink?)");
      done += static_cast<std::size_t>(got);
    }
    return out;
  }

 private:
  std::string path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

/// Where a message comes from: a chunk, or a Message record in the data section; ordered by the earliest log
/// time it can hold.
struct Unit {
  std::uint64_t start_time = 0;
  std::uint64_t offset = 0;  // of the record
  std::uint64_t length = 0;  // of the whole record, opcode and length included
  bool chunk = false;
};

/// A record's opcode and content length.
struct Prefix {
  std::uint8_t opcode = 0;
  std::uint64_t length = 0;
};

Prefix prefix_of(std::span<const std::uint8_t> nine) { return {nine[0], detail::read_u64(nine.subspan(1, 8))}; }

}  // namespace

struct Reader::Impl {
  Impl(const std::string& p, ReadOptions o) : path(p), file(p), options(o) {}

  std::string path;
  File file;
  ReadOptions options;
  std::string profile;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  Statistics stats;
  bool have_statistics = false;  // the summary had a Statistics record
  std::uint32_t metadata_count = 0;
  bool indexed = false;
  std::string truncation;

  std::uint64_t data_start = 0;  // the first record after the Header
  std::uint64_t data_end = 0;    // where the data section's records stop: the summary, the Footer, or the cut
  std::vector<Unit> units;
  std::vector<detail::MetadataIndex> metadata_records;  // where each Metadata record is
  bool metadata_known = false;                          // metadata_records lists them all

  [[noreturn]] void fail(const std::string& what) const { throw McapError(path + ": " + what); }

  // --- the file's structure ------------------------------------------------------------------------------

  void open() {
    const std::uint64_t size = file.size();
    const Bytes start = file.read(0, std::min<std::uint64_t>(size, detail::kMagic.size()));
    if (!std::equal(start.begin(), start.end(), detail::kMagic.begin())) fail("not an MCAP file (it does not begin with the MCAP magic bytes)");
    if (size < detail::kMagic.size()) return cut_short(size, "inside the magic", "", 0);

    const bool complete = has_footer();
    const std::uint64_t limit = complete ? size - detail::kFooterAndMagic : size;
    // The Header, the first record.
    const std::uint64_t header_at = detail::kMagic.size();
    if (limit - header_at < detail::kRecordPrefix) {
      if (complete) fail("the header runs past the footer");
      return cut_short(size, "inside the header", "(the header record starts at byte 8)", 0);
    }
    const Prefix h = prefix_of(file.read(header_at, detail::kRecordPrefix));
    if (h.opcode != detail::op::kHeader) fail("not an MCAP file (its first record is " + a_record(h.opcode) + ", not a header)");
    if (h.length > limit - header_at - detail::kRecordPrefix) {
      if (complete) fail("the header runs past the footer");
      return cut_short(size, "inside the header", "(the header record starts at byte 8)", 0);
    }
    profile = parse(detail::op::kHeader, header_at, file.read(header_at + detail::kRecordPrefix, h.length), detail::parse_header).profile;
    data_start = header_at + detail::kRecordPrefix + h.length;

    if (!complete) return scan(size, false);
    const std::uint64_t footer_at = limit;
    const detail::Footer footer = detail::parse_footer(file.read(footer_at + detail::kRecordPrefix, detail::kFooterContent));
    data_end = footer.summary_start != 0 ? footer.summary_start : footer_at;
    if (data_end < data_start || data_end > footer_at)
      fail("the footer's summary_start " + std::to_string(footer.summary_start) + " is outside the file");
    if (footer.summary_start != 0) read_summary(footer, footer_at);

    if (indexed) {
      if (!have_statistics) count_by_scanning();
    } else {
      scan(data_end, true);
    }
  }

  /// The file ends with a Footer record and the magic.
  bool has_footer() const {
    const std::uint64_t size = file.size();
    if (size < 2 * detail::kMagic.size() + detail::kFooterAndMagic) return false;
    const Bytes tail = file.read(size - detail::kFooterAndMagic, detail::kFooterAndMagic);
    const auto magic = std::span(tail).subspan(tail.size() - detail::kMagic.size());
    const Prefix p = prefix_of(std::span(tail).first(detail::kRecordPrefix));
    return std::equal(magic.begin(), magic.end(), detail::kMagic.begin()) && p.opcode == detail::op::kFooter && p.length == detail::kFooterContent;
  }

  /// A record's fields, with "which record" added to a field that runs past its end.
  template <typename Parse>
  auto parse(std::uint8_t opcode, std::uint64_t at, std::span<const std::uint8_t> content, Parse&& f) const
      -> std::invoke_result_t<Parse, std::span<const std::uint8_t>> {
    try {
      return f(content);
    } catch (const detail::ShortRecord& e) {
      fail(detail::record_name(opcode) + " record at byte " + std::to_string(at) + ": " + e.what());
    }
  }

  void read_summary(const detail::Footer& footer, std::uint64_t footer_at) {
    const std::uint64_t start = footer.summary_start;
    const std::uint64_t end = footer.summary_offset_start != 0 ? footer.summary_offset_start : footer_at;
    if (end < start || end > footer_at)
      fail("the footer's summary_offset_start " + std::to_string(footer.summary_offset_start) + " is outside the summary");
    // The summary CRC covers the summary, the summary offsets and the Footer up to its summary_offset_start.
    const Bytes summary = file.read(start, footer_at + detail::kRecordPrefix + 16 - start);
    if (footer.summary_crc != 0) {
      const std::uint32_t crc = detail::crc32(summary);
      if (crc != footer.summary_crc)
        fail("summary at byte " + std::to_string(start) + ": CRC mismatch (its CRC32 is " + hex32(crc) + ", the footer says " +
             hex32(footer.summary_crc) + ")");
    }
    bool have_metadata_index = false;
    const auto records = std::span(summary).first(end - start);
    for (std::uint64_t p = 0; p < records.size();) {
      const std::uint64_t at = start + p;
      if (records.size() - p < detail::kRecordPrefix) fail("summary record at byte " + std::to_string(at) + " runs past the summary's end");
      const Prefix r = prefix_of(records.subspan(p, detail::kRecordPrefix));
      if (r.length > records.size() - p - detail::kRecordPrefix)
        fail(detail::record_name(r.opcode) + " record at byte " + std::to_string(at) + " runs past the summary's end");
      const auto content = records.subspan(p + detail::kRecordPrefix, r.length);
      switch (r.opcode) {
        case detail::op::kSchema:
          add_schema(parse(r.opcode, at, content, detail::parse_schema));
          break;
        case detail::op::kChannel:
          add_channel(parse(r.opcode, at, content, detail::parse_channel));
          break;
        case detail::op::kStatistics: {
          const auto s = parse(r.opcode, at, content, detail::parse_statistics);
          stats = s.s;
          metadata_count = s.metadata_count;
          have_statistics = true;
          break;
        }
        case detail::op::kChunkIndex:
          add_chunk_index(parse(r.opcode, at, content, detail::parse_chunk_index));
          break;
        case detail::op::kMetadataIndex:
          metadata_records.push_back(parse(r.opcode, at, content, detail::parse_metadata_index));
          have_metadata_index = true;
          break;
        default:
          break;  // attachment indexes, and records this reader does not know
      }
      p += detail::kRecordPrefix + r.length;
    }
    // Metadata not indexed might still be in the data section, unless the statistics say there is none.
    metadata_known = have_metadata_index || (have_statistics && metadata_count == 0);
  }

  void add_schema(Schema s) {
    if (s.id != 0) schemas[s.id] = std::move(s);  // id 0 is invalid and to be ignored (the spec)
  }
  void add_channel(Channel c) { channels[c.id] = std::move(c); }

  void add_chunk_index(const detail::ChunkIndex& c) {
    const std::string where = "chunk index of the chunk at byte " + std::to_string(c.chunk_start_offset);
    if (c.chunk_start_offset < data_start || c.chunk_length > data_end - std::min(data_end, c.chunk_start_offset) ||
        c.chunk_length < detail::kRecordPrefix)
      fail(where + ": the chunk (" + std::to_string(c.chunk_length) + " bytes) is not inside the data section (bytes " + std::to_string(data_start) +
           " to " + std::to_string(data_end) + ")");
    check_compression(c.chunk_start_offset, c.compression);
    units.push_back({c.message_start_time, c.chunk_start_offset, c.chunk_length, true});
    indexed = true;
  }

  void check_compression(std::uint64_t chunk_at, const std::string& compression) const {
    if (compression != "" && compression != "zstd" && compression != "lz4")
      fail("chunk at byte " + std::to_string(chunk_at) + ": unsupported compression \"" + compression +
           "\" (this reader reads \"\", \"zstd\" and \"lz4\")");
  }

  // --- the data section, record by record ----------------------------------------------------------------

  /// Reads the data section's records from data_start up to `end` (exclusive): schemas, channels, messages in
  /// and outside chunks (counted into the statistics unless the summary had them), where the metadata is. In a
  /// complete file a record past `end` is an error; in a file cut short it is where the file was cut.
  void scan(std::uint64_t end, bool complete) {
    Statistics counted;
    metadata_records.clear();  // the data section lists them all (a summary's Metadata Index records too)
    std::uint64_t p = data_start;
    std::uint64_t last_chunk_end = 0;
    std::uint8_t last_opcode = detail::op::kHeader;
    bool data_end_seen = false;
    while (p < end && !data_end_seen) {
      const bool prefix_fits = end - p >= detail::kRecordPrefix;
      const Prefix r = prefix_fits ? prefix_of(file.read(p, detail::kRecordPrefix)) : Prefix{file.read(p, 1)[0], 0};
      if (!prefix_fits || r.length > end - p - detail::kRecordPrefix) {
        if (complete)
          fail(detail::record_name(r.opcode) + " record at byte " + std::to_string(p) + " runs past the end of the data section (byte " +
               std::to_string(end) + ")");
        finish_scan(counted, p);
        return cut_short(end, "inside " + a_record(r.opcode),
                         "(the " + detail::record_name(r.opcode) + " record starts at byte " + std::to_string(p) + ")", last_chunk_end);
      }
      const std::uint64_t content_at = p + detail::kRecordPrefix;
      switch (r.opcode) {
        case detail::op::kSchema:
          add_schema(parse(r.opcode, p, file.read(content_at, r.length), detail::parse_schema));
          break;
        case detail::op::kChannel:
          add_channel(parse(r.opcode, p, file.read(content_at, r.length), detail::parse_channel));
          break;
        case detail::op::kMessage: {
          const Message m = parse(r.opcode, p, file.read(content_at, r.length), detail::parse_message);
          count(counted, m);
          units.push_back({m.log_time_ns, p, detail::kRecordPrefix + r.length, false});
          break;
        }
        case detail::op::kChunk: {
          const Bytes content = file.read(content_at, r.length);
          const Bytes records = decompress_chunk(p, content);
          std::uint64_t earliest = 0;
          bool any = false;
          for_each_record(p, records, [&](std::uint8_t opcode, std::uint64_t at, std::span<const std::uint8_t> c) {
            if (opcode == detail::op::kSchema) add_schema(parse(opcode, at, c, detail::parse_schema));
            if (opcode == detail::op::kChannel) add_channel(parse(opcode, at, c, detail::parse_channel));
            if (opcode == detail::op::kMessage) {
              const Message m = parse(opcode, at, c, detail::parse_message);
              count(counted, m);
              earliest = any ? std::min(earliest, m.log_time_ns) : m.log_time_ns;
              any = true;
            }
          });
          ++counted.chunk_count;
          units.push_back({earliest, p, detail::kRecordPrefix + r.length, true});
          last_chunk_end = content_at + r.length;
          break;
        }
        case detail::op::kMetadata:
          metadata_records.push_back({p, detail::kRecordPrefix + r.length, ""});
          break;
        case detail::op::kDataEnd:
          data_end_seen = true;
          break;
        case detail::op::kFooter:
          data_end_seen = true;
          break;  // a file with no Data End (the spec's smallest file)
        default:
          break;  // attachments, message indexes, unknown opcodes
      }
      last_opcode = r.opcode;
      p = content_at + r.length;
    }
    finish_scan(counted, p);
    metadata_known = true;
    if (complete) return;
    if (data_end_seen)
      return cut_short(end, "inside the summary", "(the data section is complete and ends at byte " + std::to_string(p) + ")", last_chunk_end, true);
    cut_short(end, "after a complete " + detail::record_name(last_opcode) + " record", "(before any data end, summary or footer)", last_chunk_end);
  }

  void finish_scan(const Statistics& counted, std::uint64_t end) {
    data_end = end;
    if (!have_statistics) stats = counted;
  }

  static void count(Statistics& s, const Message& m) {
    s.message_start_time = s.message_count == 0 ? m.log_time_ns : std::min(s.message_start_time, m.log_time_ns);
    s.message_end_time = s.message_count == 0 ? m.log_time_ns : std::max(s.message_end_time, m.log_time_ns);
    ++s.message_count;
    ++s.channel_message_counts[m.channel_id];
  }

  /// An indexed file without a Statistics record: its counts, by reading every chunk once.
  void count_by_scanning() {
    Statistics counted;
    for (const Unit& u : units) {
      ++counted.chunk_count;
      for_each_unit_message(u, [&](Message&& m) { count(counted, m); });
    }
    stats = counted;
  }

  /// "a chunk", "a message index record", "an attachment record": what the file was cut inside.
  static std::string a_record(std::uint8_t opcode) {
    const std::string name = detail::record_name(opcode);
    const std::string article = std::string("aeio").find(name[0]) != std::string::npos ? "an " : "a ";
    return article + name + (opcode == detail::op::kChunk ? "" : " record");
  }

  /// The file was cut at byte `at`, `place` (`context` says more): remembered with allow_truncated, else an error.
  void cut_short(std::uint64_t at, const std::string& place, const std::string& context, std::uint64_t last_chunk_end,
                 bool data_section_complete = false) {
    const std::string n = std::to_string(at);
    const std::string more = context.empty() ? "" : " " + context;
    if (!options.allow_truncated) {
      throw McapError(
          path + (data_section_complete ? " has no footer" : " has no summary or footer") + ": it was cut short at byte " + n + ", " + place + more +
          "; " + (last_chunk_end == 0 ? "no chunk in it is complete" : "the last complete chunk ends at byte " + std::to_string(last_chunk_end)) +
          " (ReadOptions::allow_truncated reads its complete chunks)");
    }
    truncation = "ends " + place + " at byte " + n + more + "; " +
                 (last_chunk_end == 0 ? "no chunk in it is complete"
                                      : "read up to the last complete chunk, which ends at byte " + std::to_string(last_chunk_end));
  }

  // --- chunks --------------------------------------------------------------------------------------------

  /// A Chunk record's records, uncompressed, their size and CRC checked.
  Bytes decompress_chunk(std::uint64_t at, std::span<const std::uint8_t> content) const {
    std::span<const std::uint8_t> records;
    const detail::ChunkHeader c = parse(detail::op::kChunk, at, content, [&](auto b) { return detail::parse_chunk_header(b, &records); });
    const std::string where = "chunk at byte " + std::to_string(at);
    check_compression(at, c.compression);
    if (c.uncompressed_size > kMaxChunkRecords) fail(where + ": uncompressed_size " + std::to_string(c.uncompressed_size) + " is implausible");
    Bytes out;
    if (c.compression.empty()) {
      if (records.size() != c.uncompressed_size)
        fail(where + ": uncompressed, its records are " + std::to_string(records.size()) + " bytes but uncompressed_size says " +
             std::to_string(c.uncompressed_size));
      out.assign(records.begin(), records.end());
    } else if (c.compression == "zstd") {
      out = unzstd(where, records, c.uncompressed_size);
    } else {
      out = unlz4(where, records, c.uncompressed_size);
    }
    if (c.uncompressed_crc != 0) {
      const std::uint32_t crc = detail::crc32(out);
      if (crc != c.uncompressed_crc)
        fail(where + ": CRC mismatch (its records' CRC32 is " + hex32(crc) + ", the chunk says " + hex32(c.uncompressed_crc) + ")");
    }
    return out;
  }

  Bytes unzstd(const std::string& where, std::span<const std::uint8_t> in, std::uint64_t size) const {
    const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
    if (declared == ZSTD_CONTENTSIZE_ERROR) fail(where + ": zstd: not a zstd frame");
    if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != size)
      fail(where + ": zstd: the frame holds " + std::to_string(declared) + " bytes but uncompressed_size says " + std::to_string(size));
    Bytes out(static_cast<std::size_t>(size));
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(n) != 0U) fail(where + ": zstd: " + ZSTD_getErrorName(n));
    if (n != size) fail(where + ": zstd: decompressed to " + std::to_string(n) + " bytes but uncompressed_size says " + std::to_string(size));
    return out;
  }

  /// An LZ4 frame (the frame format, as MCAP's "lz4" means), decompressed.
  Bytes unlz4(const std::string& where, std::span<const std::uint8_t> in, std::uint64_t size) const {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)) != 0U) fail(where + ": lz4: cannot create a context");
    const auto free_ctx = [](LZ4F_dctx* c) { LZ4F_freeDecompressionContext(c); };
    const std::unique_ptr<LZ4F_dctx, decltype(free_ctx)> owned(ctx, free_ctx);
    Bytes out(static_cast<std::size_t>(size));
    std::size_t in_at = 0, out_at = 0;
    while (true) {
      std::size_t in_n = in.size() - in_at, out_n = out.size() - out_at;
      const std::size_t hint = LZ4F_decompress(ctx, out.data() + out_at, &out_n, in.data() + in_at, &in_n, nullptr);
      if (LZ4F_isError(hint) != 0U) fail(where + ": lz4: " + LZ4F_getErrorName(hint));
      in_at += in_n;
      out_at += out_n;
      if (hint == 0) break;  // the frame is complete
      if (in_n == 0 && out_n == 0) fail(where + ": lz4: the frame is incomplete or larger than uncompressed_size " + std::to_string(size));
    }
    if (out_at != size)
      fail(where + ": lz4: decompressed to " + std::to_string(out_at) + " bytes but uncompressed_size says " + std::to_string(size));
    return out;
  }

  /// Calls f(opcode, offset of the record in the chunk's records, content) for each record of a chunk.
  template <typename F>
  void for_each_record(std::uint64_t chunk_at, std::span<const std::uint8_t> records, F&& f) const {
    for (std::uint64_t p = 0; p < records.size();) {
      if (records.size() - p < detail::kRecordPrefix)
        fail("chunk at byte " + std::to_string(chunk_at) + ": a record at offset " + std::to_string(p) + " of its records runs past their end");
      const Prefix r = prefix_of(records.subspan(p, detail::kRecordPrefix));
      if (r.length > records.size() - p - detail::kRecordPrefix)
        fail("chunk at byte " + std::to_string(chunk_at) + ": a " + detail::record_name(r.opcode) + " record at offset " + std::to_string(p) +
             " of its records runs past their end");
      f(r.opcode, p, records.subspan(p + detail::kRecordPrefix, r.length));
      p += detail::kRecordPrefix + r.length;
    }
  }

  /// The messages of one unit, in file order.
  template <typename F>
  void for_each_unit_message(const Unit& u, F&& f) const {
    const Bytes record = file.read(u.offset, u.length);
    const Prefix r = prefix_of(std::span(record).first(detail::kRecordPrefix));
    const auto content = std::span(record).subspan(detail::kRecordPrefix);
    if (r.opcode != (u.chunk ? detail::op::kChunk : detail::op::kMessage) || r.length != content.size())
      fail("byte " + std::to_string(u.offset) + ": expected a " + (u.chunk ? "chunk" : "message") + " record of " + std::to_string(u.length) +
           " bytes (as the " + (u.chunk ? "chunk index says" : "data section said") + "), found a " + detail::record_name(r.opcode) + " record of " +
           std::to_string(detail::kRecordPrefix + r.length));
    if (!u.chunk) return f(parse(r.opcode, u.offset, content, detail::parse_message));
    const Bytes records = decompress_chunk(u.offset, content);
    for_each_record(u.offset, records, [&](std::uint8_t opcode, std::uint64_t at, std::span<const std::uint8_t> c) {
      if (opcode != detail::op::kMessage) return;
      Message m = parse(opcode, at, c, detail::parse_message);
      if (m.log_time_ns < u.start_time)
        fail("chunk at byte " + std::to_string(u.offset) + ": a message's log time " + std::to_string(m.log_time_ns) +
             " is before the chunk's message_start_time " + std::to_string(u.start_time));
      f(std::move(m));
    });
  }

  std::map<std::string, std::map<std::string, std::string>> metadata() const {
    std::vector<detail::MetadataIndex> where = metadata_records;
    if (!metadata_known) where = find_metadata();
    std::map<std::string, std::map<std::string, std::string>> out;
    for (const auto& m : where) {
      if (m.length < detail::kRecordPrefix || m.offset > file.size() || m.length > file.size() - m.offset)
        fail("metadata index points at bytes " + std::to_string(m.offset) + " to " + std::to_string(m.offset + m.length) + ", outside the file");
      const Bytes record = file.read(m.offset, m.length);
      if (record[0] != detail::op::kMetadata)
        fail("metadata index points at byte " + std::to_string(m.offset) + ", where there is a " + detail::record_name(record[0]) + " record");
      auto [name, values] = parse(detail::op::kMetadata, m.offset, std::span(record).subspan(detail::kRecordPrefix), detail::parse_metadata);
      out[std::move(name)] = std::move(values);
    }
    return out;
  }

  /// The Metadata records of a data section the summary does not index: its record prefixes, walked.
  std::vector<detail::MetadataIndex> find_metadata() const {
    std::vector<detail::MetadataIndex> found;
    for (std::uint64_t p = data_start; data_end - p >= detail::kRecordPrefix;) {
      const Prefix r = prefix_of(file.read(p, detail::kRecordPrefix));
      if (r.length > data_end - p - detail::kRecordPrefix)
        fail(detail::record_name(r.opcode) + " record at byte " + std::to_string(p) + " runs past the end of the data section");
      if (r.opcode == detail::op::kMetadata) found.push_back({p, detail::kRecordPrefix + r.length, ""});
      if (r.opcode == detail::op::kDataEnd) break;
      p += detail::kRecordPrefix + r.length;
    }
    return found;
  }
};

Reader::Reader(const std::string& path, ReadOptions options) : impl_(std::make_unique<Impl>(path, options)) {
  impl_->open();
  // for_each_message takes the units by their earliest log time (then by place in the file).
  std::stable_sort(impl_->units.begin(), impl_->units.end(), [](const Unit& a, const Unit& b) { return a.start_time < b.start_time; });
}
Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

const std::string& Reader::profile() const { return impl_->profile; }
const std::map<std::uint16_t, Schema>& Reader::schemas() const { return impl_->schemas; }
const std::map<std::uint16_t, Channel>& Reader::channels() const { return impl_->channels; }
const Statistics& Reader::statistics() const { return impl_->stats; }
bool Reader::indexed() const { return impl_->indexed; }
const std::string& Reader::truncation() const { return impl_->truncation; }
std::map<std::string, std::map<std::string, std::string>> Reader::metadata() const { return impl_->metadata(); }

void Reader::for_each_message(const std::function<void(const Message&)>& f) const {
  struct Pending {
    Message m;
    std::uint64_t ordinal;  // place in the file: the last tie-break
  };
  const auto later = [](const Pending& a, const Pending& b) {
    return std::tie(a.m.log_time_ns, a.m.channel_id, a.m.sequence, a.ordinal) > std::tie(b.m.log_time_ns, b.m.channel_id, b.m.sequence, b.ordinal);
  };
  std::priority_queue<Pending, std::vector<Pending>, decltype(later)> pending(later);
  std::uint64_t ordinal = 0;
  for (const Unit& u : impl_->units) {
    // Units come by their earliest log time: no later unit holds a message before u.start_time, so every
    // pending message before it is final. (A tie at u.start_time waits: u may hold one with a smaller channel.)
    while (!pending.empty() && pending.top().m.log_time_ns < u.start_time) {
      f(pending.top().m);
      pending.pop();
    }
    impl_->for_each_unit_message(u, [&](Message&& m) { pending.push({std::move(m), ordinal++}); });
  }
  while (!pending.empty()) {
    f(pending.top().m);
    pending.pop();
  }
}

}  // namespace vemx::mcap
