// MCAP (https://mcap.dev/spec), the container format of ROS 2 bags and Foxglove: a Writer of chunked, indexed
// files that stay readable when the writing process dies, and a Reader of the files vemx and other writers
// produce (ros2 bag, Foxglove; chunks compressed with zstd or lz4 or not at all, messages in chunks or not).
// Written from the specification; vemx's only MCAP code. The compression libraries stay inside mcap/src.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace vemx::mcap {

/// Every failure of the Writer and the Reader; its message names the file and the problem, e.g.
/// "run.mcap: chunk at byte 81234: CRC mismatch (its records' CRC32 is 0x1a2b3c4d, the chunk says 0x5e6f7a8b)".
class McapError : public std::runtime_error {
 public:
  using runtime_error::runtime_error;
};

/// A chunk's compression. The Writer writes all three; the Reader reads all three.
enum class Compression { none, zstd, lz4 };

struct WriterOptions {
  std::string profile = "ros2";
  std::string library = "vemx";
  Compression compression = Compression::zstd;
  int zstd_level = 3;
  std::uint64_t chunk_size_bytes = 1 << 20;          ///< a chunk is closed once its uncompressed records reach this
  std::uint64_t chunk_duration_ns = 10'000'000'000;  ///< ... or once it spans this much log time
};

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding;
  std::vector<std::uint8_t> data;
  bool operator==(const Schema&) const = default;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  ///< 0: no schema
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
  bool operator==(const Channel&) const = default;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::vector<std::uint8_t> data;
  bool operator==(const Message&) const = default;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;  ///< earliest and latest log time; 0 without messages
  std::uint32_t chunk_count = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;  ///< channels with at least one message
  bool operator==(const Statistics&) const = default;
};

/// Writes one MCAP file: Header, then chunks (each followed by its Message Index records), Metadata records
/// between them, and at close() Data End, the summary (Schema, Channel, Statistics, Chunk Index, Metadata
/// Index records), the Summary Offset records, the Footer and the magic. Each chunk is written and flushed to
/// the file (fflush, not fsync) before the next starts, so a file whose writer died holds its complete chunks:
/// Reader with ReadOptions::allow_truncated reads them. Schema and Channel records go into the chunk where
/// they are first needed (a schema or channel no message used goes into the data section at close) and again
/// into the summary. Not thread-safe.
class Writer {
 public:
  /// Creates or truncates `path` and writes the magic and the Header; throws McapError naming the path and
  /// the errno text. Compression::lz4 writes LZ4 frames.
  Writer(const std::string& path, WriterOptions options = {});
  /// Closes if not closed; never throws (a failure is lost: call close() to see it).
  ~Writer();
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;

  /// Ids from 1 (0 means "no schema" in a Channel).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, std::span<const std::uint8_t> data);
  /// Ids from 0; schema_id 0 or one add_schema returned, else McapError.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// A Metadata record, written to the file at once (and flushed), and its Metadata Index in the summary.
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& values);
  /// Messages in any order of log time (each chunk records its own start and end); each channel's sequence
  /// numbers count from 0. McapError for a channel id add_channel did not return, or after close().
  void write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns, std::span<const std::uint8_t> data);
  /// The last chunk, Data End (with the data section's CRC), the summary, the Summary Offset records, the
  /// Footer (with the summary's CRC) and the magic; closes the file. Idempotent. McapError on a write failure.
  void close();

  /// The file's size so far (what is flushed: the current chunk is not written until it is closed).
  std::uint64_t bytes_written() const;
  /// The counts so far: messages written (in the open chunk too), chunks written to the file.
  const Statistics& statistics() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct ReadOptions {
  /// Read a file that was cut short (no summary or footer: its writer died, or the copy is partial) up to its
  /// last complete record, instead of throwing.
  bool allow_truncated = false;
};

/// Reads one MCAP file. The constructor reads the magic, the Header and, when the file is complete, the
/// Footer and the summary (checking the summary's CRC); when it has no chunk indexes (messages outside chunks,
/// no summary, or cut short) it scans the data section instead, decompressing each chunk once (checking its
/// CRC) for its schemas, channels and counts. for_each_message decompresses one chunk at a time and checks
/// each chunk's CRC (a zero CRC means "not recorded" and is not checked). The Data End's CRC of the whole data
/// section is not checked (it would mean reading every byte of the file at open). Unknown record opcodes and
/// attachments are skipped.
class Reader {
 public:
  /// McapError: not an MCAP file (bad magic), unsupported compression, a CRC mismatch, a record past the end
  /// of the file or of its section, or a file cut short without ReadOptions::allow_truncated ("PATH has no
  /// summary or footer: it was cut short at byte N, ... (ReadOptions::allow_truncated reads its complete
  /// chunks)").
  explicit Reader(const std::string& path, ReadOptions options = {});
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;

  const std::string& profile() const;
  const std::map<std::uint16_t, Schema>& schemas() const;
  const std::map<std::uint16_t, Channel>& channels() const;
  /// From the Statistics record when the summary has one; otherwise counted while scanning.
  const Statistics& statistics() const;
  /// It had a summary with chunk indexes and a footer: messages are found through the chunk indexes.
  bool indexed() const;
  /// Why the file is not complete ("ends inside a chunk at byte N (the chunk record starts at byte P); read up
  /// to the last complete chunk, which ends at byte M"), or empty.
  const std::string& truncation() const;
  /// Every message in log-time order (ties by channel id, then sequence, then place in the file), calling
  /// f(message) for each; decompresses one chunk at a time, holding only the messages of chunks whose time
  /// ranges overlap. The messages are found through the chunk indexes, or else among the data section's
  /// complete records (in chunks or not); either way they come in log-time order. McapError for a chunk that
  /// fails to decompress or whose CRC does not match ("chunk at byte N: ...").
  void for_each_message(const std::function<void(const Message&)>& f) const;
  /// The Metadata records by name (a later record of a name replaces an earlier one).
  std::map<std::string, std::map<std::string, std::string>> metadata() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::mcap
