#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "vemx/proto/frame.hpp"

using namespace vemx;

namespace {

std::string golden(const std::string& name) {
  std::ifstream in(std::string(VEMX_GOLDEN_DIR) + "/" + name + ".hex");
  std::string hex;
  in >> hex;
  std::string bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) bytes.push_back(char(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return bytes;
}

std::map<std::string, wire::Envelope> golden_messages() {
  std::map<std::string, wire::Envelope> m;
  wire::Envelope& hello = m["hello"];
  hello.set_request_id(1);
  hello.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
  hello.mutable_hello()->set_token("secret");
  hello.mutable_hello()->set_client("golden");
  wire::Envelope& start = m["start_trial"];
  start.set_request_id(7);
  start.mutable_start_trial()->set_world("eight_rooms");
  start.mutable_start_trial()->set_condition("frontier");
  start.mutable_start_trial()->set_seed(42);
  start.mutable_start_trial()->set_minutes(12.0);
  wire::Envelope& event = m["event_ssim"];
  event.set_request_id(3);
  event.mutable_event()->set_trial_id("t000001");
  event.mutable_event()->set_tick(10);
  event.mutable_event()->set_t_s(1.0);
  event.mutable_event()->set_dropped(2);
  event.mutable_event()->mutable_ssim()->set_ssim(0.875);
  wire::Envelope& error = m["error"];
  error.set_request_id(9);
  error.mutable_error()->set_code(wire::NOT_FOUND);
  error.mutable_error()->set_message("trial_id: no trial 'x'");
  wire::Envelope& grid = m["event_map"];
  grid.set_request_id(4);
  grid.mutable_event()->set_trial_id("t000002");
  auto* map = grid.mutable_event()->mutable_map();
  map->set_width(3);
  map->set_height(2);
  map->set_resolution_m(0.05);
  map->set_origin_x(-1.5);
  map->set_origin_y(2.25);
  map->set_cells_rle(proto::encode_cells_rle({-1, -1, 0, 0, 0, 100}));
  return m;
}

}  // namespace

TEST(Frames, EncodeByteForByteAsPythonsProtobuf) {
  for (const auto& [name, envelope] : golden_messages()) {
    const std::string expected = golden(name);
    ASSERT_FALSE(expected.empty()) << name;
    EXPECT_EQ(proto::encode_frame(envelope), expected) << name;
  }
}

TEST(Frames, DecodeThePythonFramesBack) {
  for (const auto& [name, envelope] : golden_messages()) {
    proto::FrameDecoder decoder;
    const std::string bytes = golden(name);
    decoder.feed(bytes.data(), bytes.size());
    const auto payload = decoder.next();
    ASSERT_TRUE(payload) << name;
    const wire::Envelope decoded = proto::decode_envelope(*payload);
    EXPECT_EQ(decoded.SerializeAsString(), envelope.SerializeAsString()) << name;
    EXPECT_FALSE(decoder.mid_frame());
  }
  const std::string map = golden("event_map");
  const auto decoded = proto::decode_envelope(map.substr(4));
  EXPECT_EQ(proto::decode_cells_rle(decoded.event().map().cells_rle(), 6), (std::vector<std::int8_t>{-1, -1, 0, 0, 0, 100}));
  EXPECT_EQ(proto::body_name(decoded), "event");
}

TEST(Frames, ADecoderFedOneByteAtATimeYieldsEveryFrameOnce) {
  std::string stream;
  for (const auto& [name, envelope] : golden_messages()) stream += proto::encode_frame(envelope);
  proto::FrameDecoder decoder;
  int frames = 0;
  for (char c : stream) {
    decoder.feed(&c, 1);
    while (auto payload = decoder.next()) {
      proto::decode_envelope(*payload);
      ++frames;
    }
  }
  EXPECT_EQ(frames, 5);
  EXPECT_FALSE(decoder.mid_frame());
  decoder.feed("\x00\x00", 2);
  EXPECT_TRUE(decoder.mid_frame()) << "half a length prefix";
  EXPECT_EQ(decoder.wanted(), 2u);
}

TEST(Frames, OversizedAndGarbageFramesAreRefusedWithTheirCodes) {
  proto::FrameDecoder decoder(1024);
  decoder.feed("\x00\x00\x04\x01", 4);  // 1025 bytes announced
  try {
    decoder.next();
    FAIL() << "accepted a frame over the limit";
  } catch (const proto::FrameError& e) {
    EXPECT_EQ(e.code(), wire::FRAME_TOO_LARGE);
  }
  try {
    proto::decode_envelope(std::string("\xff\xff\xff", 3));
    FAIL() << "decoded garbage";
  } catch (const proto::FrameError& e) {
    EXPECT_EQ(e.code(), wire::NOT_AN_ENVELOPE);
  }
  wire::Envelope big;
  big.mutable_error()->set_message(std::string(2000, 'x'));
  EXPECT_THROW(proto::encode_frame(big, 1024), proto::FrameError);
}

TEST(CellsRle, RoundTripsLongRunsAndRefusesMalformedInput) {
  std::vector<std::int8_t> cells(100000, -1);
  for (std::size_t i = 500; i < 700; ++i) cells[i] = 100;
  cells.back() = 0;
  const std::string rle = proto::encode_cells_rle(cells);
  EXPECT_EQ(rle.size(), (2u + 1) + (2 + 1) + (3 + 1) + (1 + 1));  // runs of 500, 200, 99299 and 1: varint + value each
  EXPECT_EQ(proto::decode_cells_rle(rle, cells.size()), cells);
  EXPECT_THROW(proto::decode_cells_rle(rle, cells.size() - 1), std::invalid_argument) << "more cells than width x height";
  EXPECT_THROW(proto::decode_cells_rle(rle, cells.size() + 1), std::invalid_argument) << "fewer";
  EXPECT_THROW(proto::decode_cells_rle(std::string("\x80", 1), 1), std::invalid_argument) << "a cut-off varint";
  EXPECT_THROW(proto::decode_cells_rle(std::string("\x01", 1), 1), std::invalid_argument) << "a run without a value";
  EXPECT_THROW(proto::decode_cells_rle(std::string("\x00\x00", 2), 0), std::invalid_argument) << "an empty run";
}

TEST(Frames, AnEventFramedAroundItsEncodingDecodesAsTheWholeEnvelope) {
  wire::TrialEvent event;
  event.set_trial_id("t000003");
  event.set_tick(77);
  event.set_t_s(7.7);
  event.mutable_pose()->set_x(1.25);
  const std::string encoded = event.SerializeAsString();
  for (std::uint64_t request_id : {0ull, 5ull, 300ull}) {
    for (std::uint64_t dropped : {0ull, 1ull, 1000000ull}) {
      wire::Envelope expected;
      expected.set_request_id(request_id);
      *expected.mutable_event() = event;
      expected.mutable_event()->set_dropped(dropped);
      const std::string frame = proto::encode_event_frame(request_id, encoded, dropped);
      proto::FrameDecoder decoder;
      decoder.feed(frame.data(), frame.size());
      const auto payload = decoder.next();
      ASSERT_TRUE(payload);
      EXPECT_FALSE(decoder.mid_frame()) << "the length prefix covers the whole envelope";
      EXPECT_EQ(proto::decode_envelope(*payload).SerializeAsString(), expected.SerializeAsString()) << request_id << " " << dropped;
    }
  }
  EXPECT_THROW(proto::encode_event_frame(1, std::string(5000, 'x'), 0, 4096), proto::FrameError);
}
