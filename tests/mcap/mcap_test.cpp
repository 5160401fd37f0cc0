// vemx::mcap: files written and read back (every compression, chunks closed by size and by time, messages out of
// log-time order), files cut short at every kind of place and a writer's file copied while it is open (its
// complete chunks, exactly), corrupt bytes (a chunk's data, its CRC, the summary, the magic), files as other
// writers make them (messages outside chunks, attachments, unknown opcodes, lz4 frames of other shapes, no
// summary); and (McapPeer.*) an independent implementation, Foxglove's @mcap/core under Node (mcap_peer.mjs),
// reading vemx's files and writing files vemx reads.
#include <gtest/gtest.h>
#include <lz4frame.h>
#include <openssl/evp.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "vemx/mcap/mcap.hpp"

namespace vemx::mcap {
namespace {

using Bytes = std::vector<std::uint8_t>;
using nlohmann::json;

std::string temp_path(const std::string& name) {
  std::string test = testing::UnitTest::GetInstance()->current_test_info()->name();
  std::replace(test.begin(), test.end(), '/', '_');  // parameterized tests' names
  return testing::TempDir() + "vemx_mcap_" + test + "_" + name;
}

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

std::uint64_t le64(const Bytes& b, std::uint64_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::uint64_t>(i)];
  return v;
}

/// The records of a file as this test sees them (its own walk, not the library's): opcode, offset, size with
/// the opcode and length.
struct Rec {
  std::uint8_t opcode;
  std::uint64_t offset, size;
};
std::vector<Rec> records_of(const Bytes& f) {
  std::vector<Rec> out;
  for (std::uint64_t p = 8; p + 9 <= f.size();) {
    const std::uint64_t n = le64(f, p + 1);
    if (p + 9 + n > f.size()) break;
    out.push_back({f[p], p, 9 + n});
    if (f[p] == 0x02) break;  // the footer
    p += 9 + n;
  }
  return out;
}
std::vector<Rec> of_kind(const std::vector<Rec>& records, std::uint8_t opcode) {
  std::vector<Rec> out;
  std::copy_if(records.begin(), records.end(), std::back_inserter(out), [&](const Rec& r) { return r.opcode == opcode; });
  return out;
}

/// A chunk record's records start after opcode, length, 3 uint64, a uint32 CRC, the compression string and
/// the records' uint64 length.
std::uint64_t records_start(const Bytes& f, const Rec& chunk) {
  const std::uint64_t compression_at = chunk.offset + 9 + 28;
  const std::uint32_t n =
      f[compression_at] | (f[compression_at + 1] << 8) | (f[compression_at + 2] << 16) | (std::uint32_t(f[compression_at + 3]) << 24);
  return compression_at + 4 + n + 8;
}

std::vector<Message> read_all(const Reader& r) {
  std::vector<Message> out;
  r.for_each_message([&](const Message& m) { out.push_back(m); });
  return out;
}

/// Messages as the Reader returns them: by log time, then channel, then sequence.
std::vector<Message> by_log_time(std::vector<Message> m) {
  std::stable_sort(m.begin(), m.end(), [](const Message& a, const Message& b) {
    return std::tie(a.log_time_ns, a.channel_id, a.sequence) < std::tie(b.log_time_ns, b.channel_id, b.sequence);
  });
  return m;
}

std::string hex(const std::vector<std::uint8_t>& b) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (const std::uint8_t v : b) {
    s += digits[v >> 4];
    s += digits[v & 15];
  }
  return s;
}

/// SHA-256 of the messages' data concatenated (OpenSSL's EVP), as the peer computes it.
std::string sha256_of_data(const std::vector<Message>& messages) {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  for (const Message& m : messages) EVP_DigestUpdate(ctx, m.data.data(), m.data.size());
  unsigned char digest[32];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx, digest, &n);
  EVP_MD_CTX_free(ctx);
  return hex(std::vector<std::uint8_t>(digest, digest + n));
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const McapError& e) {
    return e.what();
  }
  return "(no McapError)";
}

// --- a recording as vemx writes one ----------------------------------------------------------------------------

/// What write_sample wrote, as the test itself counts it.
struct Sample {
  std::vector<Message> written;                 // in write order, with the sequence each should get
  std::vector<std::size_t> messages_in_chunks;  // [k]: how many messages the first k chunks hold
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::map<std::string, std::map<std::string, std::string>> metadata;
  Statistics stats;
  std::uint64_t bytes_written = 0;
};

const char* const kTopics[] = {"/scan", "/odom", "/camera/image_raw"};

/// Three schemas and channels, n messages written in arrival order: channel k % 3, 1 ms apart, each channel's
/// log time behind by its own latency (0, 5 and 31 ms, plus odd nanoseconds so no two times are equal), so the
/// log times are out of order across channels and across chunks. Data of each channel's own size.
Sample write_sample(const std::string& path, WriterOptions options, int n = 3000) {
  Sample s;
  Writer w(path, options);
  const std::uint64_t base = 1'700'000'000'000'000'000ULL;
  const std::uint64_t latency[] = {0, 5'000'333, 31'000'777};
  const int size_lo[] = {700, 80, 1500}, size_hi[] = {800, 120, 2500};
  std::vector<std::uint16_t> ids;
  for (int c = 0; c < 3; ++c) {
    const std::string name = std::string("vemx_msgs/msg/Type") + char('A' + c);
    const Bytes def(static_cast<std::size_t>(10 + c), static_cast<std::uint8_t>('a' + c));
    const std::uint16_t sid = w.add_schema(name, "ros2msg", def);
    s.schemas[sid] = {sid, name, "ros2msg", def};
    const std::map<std::string, std::string> meta = {{"offered_qos_profiles", "depth: " + std::to_string(c)}};
    const std::uint16_t cid = w.add_channel(sid, kTopics[c], "cdr", c == 1 ? std::map<std::string, std::string>{} : meta);
    s.channels[cid] = {cid, sid, kTopics[c], "cdr", c == 1 ? std::map<std::string, std::string>{} : meta};
    ids.push_back(cid);
  }
  w.add_metadata("trial", {{"condition", "lstm-learning"}, {"seed", "7"}});
  s.metadata["trial"] = {{"condition", "lstm-learning"}, {"seed", "7"}};
  s.messages_in_chunks.push_back(0);
  std::mt19937 rng(42);
  std::map<std::uint16_t, std::uint32_t> sequence;
  for (int k = 0; k < n; ++k) {
    const int c = k % 3;
    Message m;
    m.channel_id = ids[static_cast<std::size_t>(c)];
    m.sequence = sequence[m.channel_id]++;
    m.log_time_ns = base + static_cast<std::uint64_t>(k) * 1'000'000ULL - latency[c];
    m.publish_time_ns = m.log_time_ns - 1000;
    m.data.resize(static_cast<std::size_t>(std::uniform_int_distribution<int>(size_lo[c], size_hi[c])(rng)));
    for (auto& b : m.data) b = static_cast<std::uint8_t>(rng() & 0x1F);  // compressible, not trivially
    w.write(m.channel_id, m.log_time_ns, m.publish_time_ns, m.data);
    s.written.push_back(m);
    if (w.statistics().chunk_count == s.messages_in_chunks.size()) s.messages_in_chunks.push_back(s.written.size());
    if (k == n / 2) {
      w.add_metadata("halfway", {{"messages", std::to_string(k + 1)}});
      s.metadata["halfway"] = {{"messages", std::to_string(k + 1)}};
    }
  }
  w.close();
  s.stats = w.statistics();
  s.bytes_written = w.bytes_written();
  // The last chunk reached the file at close().
  while (s.messages_in_chunks.size() <= s.stats.chunk_count) s.messages_in_chunks.push_back(s.written.size());
  return s;
}

WriterOptions small_chunks(Compression c) {
  WriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = 64 * 1024;
  return o;
}

/// The statistics the test expects of a sample's first `count` messages (in `chunks` chunks).
Statistics expected_statistics(const std::vector<Message>& messages, std::uint32_t chunks) {
  Statistics s;
  for (const Message& m : messages) {
    s.message_start_time = s.message_count == 0 ? m.log_time_ns : std::min(s.message_start_time, m.log_time_ns);
    s.message_end_time = s.message_count == 0 ? m.log_time_ns : std::max(s.message_end_time, m.log_time_ns);
    ++s.message_count;
    ++s.channel_message_counts[m.channel_id];
  }
  s.chunk_count = chunks;
  return s;
}

// --- round trips -----------------------------------------------------------------------------------------------

const Compression kCompressions[] = {Compression::none, Compression::zstd, Compression::lz4};
std::string name_of(Compression c) { return c == Compression::none ? "none" : c == Compression::zstd ? "zstd" : "lz4"; }

TEST(McapRoundTrip, EveryMessageBackInLogTimeOrderWithExactStatistics) {
  for (const Compression c : kCompressions) {
    SCOPED_TRACE(name_of(c));
    const std::string path = temp_path("sample.mcap");
    const Sample s = write_sample(path, small_chunks(c));
    ASSERT_GT(s.stats.chunk_count, 10U) << "the sample should span many chunks";
    EXPECT_EQ(s.stats, expected_statistics(s.written, s.stats.chunk_count));
    EXPECT_EQ(s.bytes_written, std::filesystem::file_size(path));

    const Reader r(path);
    EXPECT_TRUE(r.indexed());
    EXPECT_EQ(r.truncation(), "");
    EXPECT_EQ(r.profile(), "ros2");
    EXPECT_EQ(r.schemas(), s.schemas);
    EXPECT_EQ(r.channels(), s.channels);
    EXPECT_EQ(r.statistics(), s.stats);
    EXPECT_EQ(r.metadata(), s.metadata);
    const std::vector<Message> got = read_all(r);
    const std::vector<Message> want = by_log_time(s.written);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], want[i]) << "message " << i;
    // The log times really were out of order in the file: the order above is the reader's doing.
    EXPECT_NE(by_log_time(s.written), s.written);
  }
}

TEST(McapRoundTrip, EachChunkIsFollowedByOneMessageIndexPerChannelAndIndexedInTheSummary) {
  for (const Compression c : kCompressions) {
    SCOPED_TRACE(name_of(c));
    const std::string path = temp_path("sample.mcap");
    const Sample s = write_sample(path, small_chunks(c), 600);
    const Bytes f = read_bytes(path);
    const auto recs = records_of(f);
    const auto chunks = of_kind(recs, 0x06);
    ASSERT_EQ(chunks.size(), s.stats.chunk_count);
    ASSERT_EQ(of_kind(recs, 0x08).size(), chunks.size()) << "one chunk index per chunk";
    std::size_t entries = 0;
    for (std::size_t i = 0; i < recs.size(); ++i) {
      if (recs[i].opcode != 0x06) continue;
      std::size_t indexes = 0;
      while (i + 1 + indexes < recs.size() && recs[i + 1 + indexes].opcode == 0x07) ++indexes;
      if (recs[i].offset == chunks.back().offset) {
        EXPECT_GE(indexes, 1U);  // the last chunk may hold fewer messages than channels
      } else {
        EXPECT_EQ(indexes, 3U) << "the chunk at byte " << recs[i].offset << " holds messages of all three channels";
      }
      if (c != Compression::none) continue;
      // Uncompressed, the records lie in the file: each index entry is (log time, offset in the records) of a
      // Message record of its channel.
      const std::uint64_t records_at = records_start(f, recs[i]);
      for (std::size_t k = i + 1; k <= i + indexes; ++k) {
        const std::uint64_t at = recs[k].offset + 9;
        const std::uint16_t channel = static_cast<std::uint16_t>(f[at] | (f[at + 1] << 8));
        const std::uint64_t n = le64(f, at + 2) & 0xFFFFFFFFU;
        for (std::uint64_t e = 0; e < n / 16; ++e, ++entries) {
          const std::uint64_t log_time = le64(f, at + 6 + 16 * e), offset = le64(f, at + 6 + 16 * e + 8);
          ASSERT_EQ(f[records_at + offset], 0x05) << "message index entry " << e << " of channel " << channel;
          EXPECT_EQ(f[records_at + offset + 9] | (f[records_at + offset + 10] << 8), channel);
          EXPECT_EQ(le64(f, records_at + offset + 9 + 6), log_time);
        }
      }
    }
    if (c == Compression::none) {
      EXPECT_EQ(entries, s.written.size()) << "an index entry for every message";
    }
    // The summary's groups, in the order the writer promises, then a Summary Offset per group and the footer.
    std::vector<std::uint8_t> after_data_end;
    bool seen = false;
    for (const Rec& r : recs) {
      if (seen && (after_data_end.empty() || after_data_end.back() != r.opcode)) after_data_end.push_back(r.opcode);
      seen = seen || r.opcode == 0x0F;
    }
    EXPECT_EQ(after_data_end, (std::vector<std::uint8_t>{0x03, 0x04, 0x0B, 0x08, 0x0D, 0x0E, 0x02}));
    EXPECT_EQ(of_kind(recs, 0x0E).size(), 5U);
    EXPECT_EQ(f.size(), recs.back().offset + recs.back().size + 8) << "the footer, then the magic";
  }
}

TEST(McapWriter, ClosesAChunkOnceItSpansTheChunkDuration) {
  const std::string path = temp_path("duration.mcap");
  WriterOptions o;
  o.chunk_duration_ns = 100'000'000;  // 100 ms; the size limit stays far off
  {
    Writer w(path, o);
    const auto ch = w.add_channel(0, "/tick", "cdr");
    const Bytes data = {1, 2, 3};
    for (int i = 0; i < 1000; ++i) w.write(ch, static_cast<std::uint64_t>(i) * 1'000'000ULL, 0, data);
  }
  // Messages 0..100 span 100 ms and close the first chunk, then 101..201, ...: 9 chunks of 101, one of 91.
  const Reader r(path);
  EXPECT_EQ(r.statistics().chunk_count, 10U);
  EXPECT_EQ(r.statistics().message_count, 1000U);
  EXPECT_EQ(r.statistics().message_start_time, 0U);
  EXPECT_EQ(r.statistics().message_end_time, 999'000'000U);
}

TEST(McapReader, TiesInLogTimeGoByChannelThenSequence) {
  const std::string path = temp_path("ties.mcap");
  WriterOptions o;
  o.chunk_size_bytes = 200;  // a few messages per chunk, so ties cross chunks
  {
    Writer w(path, o);
    const auto a = w.add_channel(0, "/a", "cdr");
    const auto b = w.add_channel(0, "/b", "cdr");
    for (int i = 0; i < 40; ++i) {
      const Bytes data(20, static_cast<std::uint8_t>(i));
      w.write(i % 2 == 0 ? b : a, static_cast<std::uint64_t>(1000 + i / 8), 0, data);  // 8 messages per time
    }
  }
  const std::vector<Message> got = read_all(Reader(path));
  ASSERT_EQ(got.size(), 40U);
  for (std::size_t i = 1; i < got.size(); ++i) {
    const auto& p = got[i - 1];
    const auto& m = got[i];
    EXPECT_LT(std::tie(p.log_time_ns, p.channel_id, p.sequence), std::tie(m.log_time_ns, m.channel_id, m.sequence)) << i;
  }
}

TEST(McapReader, AFileWithoutMessagesHasItsUnusedChannelsAndSchemas) {
  const std::string path = temp_path("empty.mcap");
  {
    Writer w(path, {});
    const auto s = w.add_schema("std_msgs/msg/Empty", "ros2msg", {});
    w.add_channel(s, "/nothing", "cdr", {{"k", "v"}});
  }
  const Reader r(path);
  EXPECT_EQ(r.statistics(), Statistics{});
  ASSERT_EQ(r.channels().size(), 1U);
  EXPECT_EQ(r.channels().at(0).topic, "/nothing");
  EXPECT_EQ(r.channels().at(0).metadata.at("k"), "v");
  EXPECT_EQ(r.schemas().at(1).name, "std_msgs/msg/Empty");
  EXPECT_TRUE(read_all(r).empty());
  // The unused channel is in the data section too, not only in the summary.
  const auto recs = records_of(read_bytes(path));
  EXPECT_LT(of_kind(recs, 0x04).front().offset, of_kind(recs, 0x0F).front().offset);
}

TEST(McapWriter, RefusesUnknownIdsAndWritesAfterClose) {
  const std::string path = temp_path("errors.mcap");
  Writer w(path, {});
  EXPECT_NE(error_of([&] { w.add_channel(5, "/x", "cdr"); }).find("unknown schema id 5"), std::string::npos);
  EXPECT_NE(error_of([&] { w.write(0, 1, 1, {}); }).find("unknown channel id 0"), std::string::npos);
  const auto ch = w.add_channel(0, "/x", "cdr");
  w.write(ch, 1, 1, {});
  w.close();
  w.close();  // idempotent
  EXPECT_NE(error_of([&] { w.write(ch, 2, 2, {}); }).find("after close"), std::string::npos);
  EXPECT_EQ(Reader(path).statistics().message_count, 1U);
  const std::string missing = testing::TempDir() + "no_such_dir/x.mcap";
  const std::string e = error_of([&] { Writer(missing, {}); });
  EXPECT_NE(e.find(missing), std::string::npos) << e;
  EXPECT_NE(e.find("No such file or directory"), std::string::npos) << e;
}

// --- files cut short -------------------------------------------------------------------------------------------

TEST(McapTruncated, CutAnywhereReadsExactlyTheCompleteChunksOnlyWhenAllowed) {
  const std::string path = temp_path("whole.mcap");
  const Sample s = write_sample(path, small_chunks(Compression::zstd), 1500);
  const Bytes f = read_bytes(path);
  const auto recs = records_of(f);
  const auto chunks = of_kind(recs, 0x06);
  ASSERT_GE(chunks.size(), 5U);
  const std::uint64_t header_end = recs.front().offset + recs.front().size;
  const std::uint64_t data_end_at = of_kind(recs, 0x0F).front().offset;
  const std::uint64_t summary_at = data_end_at + 13;
  const auto chunk_end = [&](std::size_t k) { return chunks[k].offset + chunks[k].size; };

  struct Cut {
    std::string what;
    std::uint64_t at;
    std::size_t complete_chunks;
    std::string says;  // in the error without allow_truncated
  };
  const std::vector<Cut> cuts = {
      {"inside the magic", 5, 0, "inside the magic"},
      {"inside the header", 12, 0, "inside the header"},
      {"right after the header", header_end, 0, "after a complete header record"},
      {"inside the first chunk", chunks[0].offset + chunks[0].size / 2, 0,
       "inside a chunk (the chunk record starts at byte " + std::to_string(chunks[0].offset) + ")"},
      {"inside the third chunk's header", chunks[2].offset + 20, 2,
       "inside a chunk (the chunk record starts at byte " + std::to_string(chunks[2].offset) + ")"},
      {"inside the fourth chunk", chunks[3].offset + chunks[3].size - 1, 3, "inside a chunk"},
      {"right after the third chunk", chunk_end(2), 3, "after a complete chunk record"},
      {"inside the third chunk's message indexes", chunk_end(2) + 30, 3, "inside a message index record"},
      {"right after the third chunk's message indexes", chunks[3].offset, 3, "after a complete message index record"},
      {"inside the Data End", data_end_at + 4, chunks.size(), "inside a data end record"},
      {"right after the Data End", summary_at, chunks.size(), "inside the summary"},
      {"inside the summary", summary_at + 100, chunks.size(), "inside the summary"},
      {"inside the footer", f.size() - 20, chunks.size(), "inside the summary"},
      {"inside the trailing magic", f.size() - 3, chunks.size(), "inside the summary"},
  };
  for (const Cut& c : cuts) {
    SCOPED_TRACE(c.what + " (byte " + std::to_string(c.at) + ")");
    const std::string cut_path = temp_path("cut.mcap");
    write_bytes(cut_path, Bytes(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(c.at)));

    const std::string e = error_of([&] { Reader r(cut_path); });
    EXPECT_NE(e.find(cut_path), std::string::npos) << e;
    EXPECT_NE(e.find(c.at >= summary_at ? " has no footer: it was cut short at byte " + std::to_string(c.at)
                                        : " has no summary or footer: it was cut short at byte " + std::to_string(c.at)),
              std::string::npos)
        << e;
    EXPECT_NE(e.find(c.says), std::string::npos) << e;
    EXPECT_NE(e.find("ReadOptions::allow_truncated"), std::string::npos) << e;
    if (c.complete_chunks > 0 && c.complete_chunks < chunks.size()) {
      EXPECT_NE(e.find("the last complete chunk ends at byte " + std::to_string(chunk_end(c.complete_chunks - 1))), std::string::npos) << e;
    }

    const Reader r(cut_path, {.allow_truncated = true});
    EXPECT_FALSE(r.indexed());
    EXPECT_NE(r.truncation().find("ends "), std::string::npos) << r.truncation();
    EXPECT_NE(r.truncation().find("at byte " + std::to_string(c.at)), std::string::npos) << r.truncation();
    const std::vector<Message> complete(s.written.begin(), s.written.begin() + static_cast<std::ptrdiff_t>(s.messages_in_chunks[c.complete_chunks]));
    EXPECT_EQ(read_all(r), by_log_time(complete));
    if (c.at >= summary_at) {
      EXPECT_EQ(r.statistics(), s.stats);
    } else {
      EXPECT_EQ(r.statistics(), expected_statistics(complete, static_cast<std::uint32_t>(c.complete_chunks)));
    }
    // Schemas and channels come from the complete chunks, where they were first needed.
    if (c.complete_chunks > 0) {
      EXPECT_EQ(r.channels(), s.channels);
      EXPECT_EQ(r.schemas(), s.schemas);
    }
    if (c.at > header_end) {
      EXPECT_EQ(r.profile(), "ros2");
    }
    // The first metadata record was written before any chunk.
    if (c.at >= chunks[0].offset) {
      EXPECT_EQ(r.metadata().at("trial"), s.metadata.at("trial"));
    }
  }
}

TEST(McapTruncated, AWriterNeverClosedLeavesItsCompleteChunksReadable) {
  const std::string path = temp_path("open.mcap");
  const std::string copy = temp_path("copy.mcap");
  WriterOptions o = small_chunks(Compression::zstd);
  Writer w(path, o);
  const auto ch = w.add_channel(w.add_schema("S", "ros2msg", {}), "/x", "cdr");
  std::vector<Message> written;
  std::mt19937 rng(1);
  const auto write_one = [&] {
    Message m{ch, static_cast<std::uint32_t>(written.size()), 1000 + written.size() * 10, 5,
              Bytes(500 + rng() % 500, static_cast<std::uint8_t>(rng()))};
    w.write(m.channel_id, m.log_time_ns, m.publish_time_ns, m.data);
    written.push_back(m);
  };
  while (w.statistics().chunk_count < 3) write_one();
  const std::size_t in_three_chunks = written.size();
  for (int i = 0; i < 20; ++i) write_one();  // into the fourth chunk, still open
  ASSERT_EQ(w.statistics().chunk_count, 3U);
  w.add_metadata("during", {{"k", "v"}});
  // What a process killed now would leave behind: the file as it is on disk.
  ASSERT_EQ(w.bytes_written(), std::filesystem::file_size(path));
  std::filesystem::copy_file(path, copy, std::filesystem::copy_options::overwrite_existing);

  EXPECT_NE(error_of([&] { Reader r(copy); }).find("has no summary or footer: it was cut short at byte " + std::to_string(w.bytes_written())),
            std::string::npos);
  const Reader r(copy, {.allow_truncated = true});
  EXPECT_NE(r.truncation().find("after a complete metadata record"), std::string::npos) << r.truncation();
  EXPECT_EQ(read_all(r), std::vector<Message>(written.begin(), written.begin() + static_cast<std::ptrdiff_t>(in_three_chunks)));
  EXPECT_EQ(r.statistics().chunk_count, 3U);
  EXPECT_EQ(r.statistics().message_count, in_three_chunks);
  EXPECT_EQ(r.metadata().at("during").at("k"), "v");
  EXPECT_EQ(r.channels().at(ch).topic, "/x");

  w.close();
  EXPECT_EQ(read_all(Reader(path)), written);
}

// --- corrupt files ---------------------------------------------------------------------------------------------

TEST(McapCorrupt, AByteInsideAChunkNamesTheChunk) {
  for (const Compression c : {Compression::none, Compression::zstd, Compression::lz4}) {
    SCOPED_TRACE(static_cast<int>(c));
    const std::string path = temp_path("sample.mcap");
    write_sample(path, small_chunks(c), 600);
    Bytes f = read_bytes(path);
    const Rec chunk = of_kind(records_of(f), 0x06).at(2);
    const std::uint64_t from = records_start(f, chunk);
    f[from + (chunk.offset + chunk.size - from) / 2] ^= 0x5A;
    const std::string bad = temp_path("bad.mcap");
    write_bytes(bad, f);
    const std::string chunk_at = "chunk at byte " + std::to_string(chunk.offset) + ": ";
    // Indexed: found when the chunk is read.
    const std::string e = error_of([&] { read_all(Reader(bad)); });
    EXPECT_NE(e.find(bad + ": " + chunk_at), std::string::npos) << e;
    if (c == Compression::none) {
      EXPECT_NE(e.find("CRC mismatch"), std::string::npos) << e;
    }
    // Scanned (the file cut short after it): found at open, allowed truncation or not.
    write_bytes(bad, Bytes(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(chunk.offset + chunk.size)));
    const std::string e2 = error_of([&] { Reader r(bad, {.allow_truncated = true}); });
    EXPECT_NE(e2.find(chunk_at), std::string::npos) << e2;
  }
}

TEST(McapCorrupt, AChunkCrcThatDoesNotMatch) {
  const std::string path = temp_path("sample.mcap");
  write_sample(path, small_chunks(Compression::zstd), 600);
  Bytes f = read_bytes(path);
  const Rec chunk = of_kind(records_of(f), 0x06).at(1);
  f[chunk.offset + 9 + 24] ^= 0x01;  // uncompressed_crc's low byte
  write_bytes(path, f);
  const std::string e = error_of([&] { read_all(Reader(path)); });
  EXPECT_NE(e.find("chunk at byte " + std::to_string(chunk.offset) + ": CRC mismatch"), std::string::npos) << e;
}

TEST(McapCorrupt, TheSummaryCrc) {
  const std::string path = temp_path("sample.mcap");
  write_sample(path, small_chunks(Compression::zstd), 300);
  Bytes f = read_bytes(path);
  const Rec channel = of_kind(records_of(f), 0x04).back();  // the summary's last Channel record
  f[channel.offset + channel.size - 1] ^= 0x20;
  write_bytes(path, f);
  const std::string e = error_of([&] { Reader r(path); });
  EXPECT_NE(e.find("summary at byte"), std::string::npos) << e;
  EXPECT_NE(e.find("CRC mismatch"), std::string::npos) << e;
}

TEST(McapCorrupt, NotAnMcapFile) {
  const std::string path = temp_path("not.mcap");
  write_bytes(path, {'{', '"', 'a', '"', ':', ' ', '1', '}', '\n', ' ', ' ', ' '});
  const std::string e = error_of([&] { Reader r(path); });
  EXPECT_NE(e.find(path + ": not an MCAP file"), std::string::npos) << e;
  write_bytes(path, {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n', 0x05, 0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_NE(error_of([&] { Reader r(path); }).find("not an MCAP file (its first record is a message"), std::string::npos);
  EXPECT_NE(error_of([&] { Reader r(temp_path("missing.mcap")); }).find("cannot open: No such file or directory"), std::string::npos);
}

// --- files as other writers make them --------------------------------------------------------------------------

/// Bytes built field by field, little-endian, as the spec lays them out (the test's own, not the library's).
struct Build {
  Bytes b;
  Build& u8(std::uint8_t v) {
    b.push_back(v);
    return *this;
  }
  Build& le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    return *this;
  }
  Build& u16(std::uint16_t v) { return le(v, 2); }
  Build& u32(std::uint32_t v) { return le(v, 4); }
  Build& u64(std::uint64_t v) { return le(v, 8); }
  Build& raw(const Bytes& v) {
    b.insert(b.end(), v.begin(), v.end());
    return *this;
  }
  Build& str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Build& record(std::uint8_t opcode, const Build& content) {
    u8(opcode).u64(content.b.size());
    return raw(content.b);
  }
};

Build schema_record(std::uint16_t id, const std::string& name) { return Build().u16(id).str(name).str("ros2msg").u32(3).raw({'a', 'b', 'c'}); }
Build channel_record(std::uint16_t id, std::uint16_t schema, const std::string& topic) {
  return Build().u16(id).u16(schema).str(topic).str("cdr").u32(0);  // no metadata: an empty map
}
Build message_record(const Message& m) { return Build().u16(m.channel_id).u32(m.sequence).u64(m.log_time_ns).u64(m.publish_time_ns).raw(m.data); }
Build chunk_record(std::uint64_t start, std::uint64_t end, const Bytes& records, const std::string& compression, const Bytes& compressed) {
  // uncompressed_crc 0: "not recorded", which readers must accept.
  return Build().u64(start).u64(end).u64(records.size()).u32(0).str(compression).u64(compressed.size()).raw(compressed);
}

/// An LZ4 frame unlike the Writer's: no content size, block checksums, independent 64 KB blocks.
Bytes lz4_frame_of_another_shape(const Bytes& in) {
  LZ4F_preferences_t prefs{};
  prefs.frameInfo.blockSizeID = LZ4F_max64KB;
  prefs.frameInfo.blockMode = LZ4F_blockIndependent;
  prefs.frameInfo.blockChecksumFlag = LZ4F_blockChecksumEnabled;
  prefs.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
  Bytes out(LZ4F_compressFrameBound(in.size(), &prefs));
  const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
  EXPECT_EQ(LZ4F_isError(n), 0U);
  out.resize(n);
  return out;
}

TEST(McapForeign, MessagesOutsideChunksAttachmentsUnknownOpcodesAndAnLz4FrameOfAnotherShape) {
  const auto msg = [](std::uint16_t ch, std::uint32_t seq, std::uint64_t t, std::size_t n) {
    Bytes d(n);
    for (std::size_t i = 0; i < n; ++i) d[i] = static_cast<std::uint8_t>((i * 7 + t) & 0xFF);
    return Message{ch, seq, t, t + 1, d};
  };
  Build f;
  f.raw({0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
  f.record(0x01, Build().str("ros2").str("another writer"));
  f.record(0x03, schema_record(1, "pkg/msg/A"));
  f.record(0x04, channel_record(3, 1, "/loose"));
  std::vector<Message> all;
  for (std::uint32_t i = 0; i < 5; ++i) {
    all.push_back(msg(3, i, 100 + 20 * i, 16));
    f.record(0x05, message_record(all.back()));
  }
  f.record(0x09, Build().u64(1).u64(2).str("calib.yaml").str("text/yaml").u64(4).raw({'a', 'b', 'c', 'd'}).u32(0));  // an attachment
  f.record(0x80, Build().raw({1, 2, 3}));                                                                            // a private record
  // An uncompressed chunk introducing its own schema and channel, with an unknown record inside.
  Build inner;
  inner.record(0x03, schema_record(2, "pkg/msg/B"));
  inner.record(0x04, channel_record(7, 2, "/chunked"));
  inner.record(0x7E, Build().u32(42));  // an opcode this reader does not know
  for (std::uint32_t i = 0; i < 4; ++i) {
    all.push_back(msg(7, i, 110 + 20 * i, 40));
    inner.record(0x05, message_record(all.back()));
  }
  f.record(0x06, chunk_record(110, 170, inner.b, "", inner.b));
  // An lz4 chunk of several blocks, on both channels.
  Build big;
  for (std::uint32_t i = 0; i < 12; ++i) {
    all.push_back(msg(i % 2 == 0 ? 3 : 7, 5 + i, 200 + i, 30'000));
    big.record(0x05, message_record(all.back()));
  }
  f.record(0x06, chunk_record(200, 211, big.b, "lz4", lz4_frame_of_another_shape(big.b)));
  f.record(0x0C, Build().str("robot").u32(0));   // metadata with no entries
  f.record(0x0F, Build().u32(0));                // Data End, no CRC
  f.record(0x02, Build().u64(0).u64(0).u32(0));  // a footer with no summary
  f.raw({0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
  const std::string path = temp_path("foreign.mcap");
  write_bytes(path, f.b);

  const Reader r(path);
  EXPECT_FALSE(r.indexed());
  EXPECT_EQ(r.truncation(), "");
  EXPECT_EQ(r.profile(), "ros2");
  EXPECT_EQ(r.schemas().size(), 2U);
  ASSERT_EQ(r.channels().size(), 2U);
  EXPECT_EQ(r.channels().at(7).topic, "/chunked");
  EXPECT_EQ(read_all(r), by_log_time(all));
  EXPECT_EQ(r.statistics(), expected_statistics(all, 2));
  EXPECT_EQ(r.metadata(), (std::map<std::string, std::map<std::string, std::string>>{{"robot", {}}}));
}

TEST(McapForeign, UnsupportedCompressionIsNamed) {
  Build f;
  f.raw({0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
  f.record(0x01, Build().str("").str(""));
  f.record(0x06, chunk_record(0, 0, {1, 2, 3}, "bz2", {9, 9}));
  f.record(0x0F, Build().u32(0));
  f.record(0x02, Build().u64(0).u64(0).u32(0));
  f.raw({0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
  const std::string path = temp_path("bz2.mcap");
  write_bytes(path, f.b);
  const std::string e = error_of([&] { Reader r(path); });
  EXPECT_NE(e.find("chunk at byte 25: unsupported compression \"bz2\""), std::string::npos) << e;
}

// --- the independent implementation: Foxglove's @mcap/core under Node --------------------------------------------

/// The peer's one JSON answer to `args` (after PEER_DIR).
json peer(const std::string& args) {
  const std::string base = temp_path("peer");
  const std::string command = std::string("'") + VEMX_NODE + "' '" + VEMX_MCAP_PEER_SCRIPT + "' '" + VEMX_MCAP_PEER_DIR + "' " + args + " > '" +
                              base + ".out' 2> '" + base + ".err'";
  const int rc = std::system(command.c_str());
  std::ifstream out(base + ".out"), err(base + ".err");
  std::stringstream text, errors;
  text << out.rdbuf();
  errors << err.rdbuf();
  if (rc != 0) {
    ADD_FAILURE() << "the MCAP peer failed (" << rc << "): " << command << "\n"
                  << text.str() << errors.str() << "(are its packages installed? ctest runs mcap_peer_setup.sh first)";
    return json::object();
  }
  return json::parse(text.str());
}

json schemas_json(const std::map<std::uint16_t, Schema>& schemas) {
  json out = json::array();
  for (const auto& [id, s] : schemas) out.push_back({{"id", id}, {"name", s.name}, {"encoding", s.encoding}, {"data_hex", hex(s.data)}});
  return out;
}
json channels_json(const std::map<std::uint16_t, Channel>& channels) {
  json out = json::array();
  for (const auto& [id, c] : channels)
    out.push_back({{"id", id}, {"topic", c.topic}, {"schema_id", c.schema_id}, {"message_encoding", c.message_encoding}, {"metadata", c.metadata}});
  return out;
}
/// What the peer says of messages in log-time order (describeMessages in mcap_peer.mjs), computed here.
json messages_json(const std::vector<Message>& in_order, const std::map<std::uint16_t, Channel>& channels) {
  json counts = json::object(), from_zero = json::object();
  std::map<std::string, std::vector<std::uint32_t>> sequences;
  for (const Message& m : in_order) {
    const std::string& topic = channels.at(m.channel_id).topic;
    counts[topic] = counts.value(topic, 0) + 1;
    sequences[topic].push_back(m.sequence);
  }
  for (auto& [topic, s] : sequences) {
    std::sort(s.begin(), s.end());
    bool ok = true;
    for (std::size_t i = 0; i < s.size(); ++i) ok = ok && s[i] == i;
    from_zero[topic] = ok;
  }
  return {{"message_count", in_order.size()},
          {"counts", counts},
          {"in_order", true},
          {"sequences_from_zero", from_zero},
          {"messages_sha256", sha256_of_data(in_order)},
          {"first_log_time", std::to_string(in_order.front().log_time_ns)},
          {"last_log_time", std::to_string(in_order.back().log_time_ns)},
          {"first_data_hex", hex(in_order.front().data)},
          {"last_data_hex", hex(in_order.back().data)}};
}

TEST(McapPeer, ReadsVemxFilesAsWritten) {
  for (const auto& [c, name] : {std::pair{Compression::zstd, "zstd"}, std::pair{Compression::none, ""}, std::pair{Compression::lz4, "lz4"}}) {
    SCOPED_TRACE(std::string("compression \"") + name + "\"");
    const std::string path = temp_path(std::string(name) + ".mcap");
    const Sample s = write_sample(path, small_chunks(c), 3000);
    const json want_messages = messages_json(by_log_time(s.written), s.channels);
    json counts_by_id = json::object();
    for (const auto& [id, n] : s.stats.channel_message_counts) counts_by_id[std::to_string(id)] = std::to_string(n);
    const json want_statistics = {{"message_count", std::to_string(s.stats.message_count)},
                                  {"schema_count", s.schemas.size()},
                                  {"channel_count", s.channels.size()},
                                  {"attachment_count", 0},
                                  {"metadata_count", s.metadata.size()},
                                  {"chunk_count", s.stats.chunk_count},
                                  {"message_start_time", std::to_string(s.stats.message_start_time)},
                                  {"message_end_time", std::to_string(s.stats.message_end_time)},
                                  {"channel_message_counts", counts_by_id}};
    for (const std::string mode : {"", " --stream"}) {
      SCOPED_TRACE("peer" + mode);
      const json got = peer("'" + path + "'" + mode);
      if (got.contains("error")) FAIL() << got["error"];
      if (mode.empty()) {
        EXPECT_EQ(got["indexed"], true);
        EXPECT_EQ(got["data_section_crc_ok"], true) << "Data End's CRC against node's zlib.crc32";
      }
      EXPECT_EQ(got["profile"], "ros2");
      EXPECT_EQ(got["library"], "vemx");
      EXPECT_EQ(got["schemas"], schemas_json(s.schemas));
      EXPECT_EQ(got["channels"], channels_json(s.channels));
      EXPECT_EQ(got["statistics"], want_statistics);
      EXPECT_EQ(got["chunk_count"], s.stats.chunk_count);
      EXPECT_EQ(got["chunk_compressions"], json::array({name}));
      EXPECT_EQ(got["metadata"], json(s.metadata));
      for (const auto& [key, value] : want_messages.items()) EXPECT_EQ(got[key], value) << key;
    }
  }
}

TEST(McapPeer, VemxReadsThePeersFiles) {
  for (const std::string mode : {"zstd", "none", "unchunked"}) {
    SCOPED_TRACE("the peer writing " + mode);
    const std::string path = temp_path(mode + ".mcap");
    const json wrote = peer("--write '" + path + "' --compression " + mode);
    if (wrote.contains("error")) FAIL() << wrote["error"];
    const Reader r(path);
    EXPECT_EQ(r.indexed(), mode != "unchunked");
    EXPECT_EQ(r.truncation(), "");
    EXPECT_EQ(r.profile(), wrote["profile"]);
    EXPECT_EQ(schemas_json(r.schemas()), wrote["schemas"]);
    EXPECT_EQ(channels_json(r.channels()), wrote["channels"]);
    EXPECT_EQ(json(r.metadata()), wrote["metadata"]);
    const std::vector<Message> got = read_all(r);
    ASSERT_FALSE(got.empty());
    const json mine = messages_json(got, r.channels());
    for (const auto& [key, value] : wrote.items())
      if (mine.contains(key)) {
        EXPECT_EQ(mine[key], value) << key;
      }
    EXPECT_EQ(r.statistics().message_count, wrote["message_count"].get<std::uint64_t>());
    EXPECT_EQ(r.statistics().message_start_time, std::stoull(wrote["first_log_time"].get<std::string>()));
    EXPECT_EQ(r.statistics().message_end_time, std::stoull(wrote["last_log_time"].get<std::string>()));
    // The peer's own linear reader agrees with its writer: a check of the peer, not of vemx. (Not its indexed
    // reader: @mcap/core 2.2.2's McapWriter without chunks writes Metadata Index records whose offsets point at
    // the first Schema record, which McapIndexedReader.readMetadata refuses; vemx's Reader scans such a file.)
    const json back = peer("'" + path + "' --stream");
    EXPECT_EQ(back["messages_sha256"], wrote["messages_sha256"]);
  }
}

}  // namespace
}  // namespace vemx::mcap
