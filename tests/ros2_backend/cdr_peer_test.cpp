// Byte layout against an independent serializer: for every ROS 2 message type vemx speaks, the CDR bytes
// Cyclone DDS puts on the wire for chosen samples (cdr::Codec) equal those @foxglove/rosmsg2-serialization
// writes from ROS 2 Humble's definitions (cdr_peer.mjs), the peer reads vemx's bytes as the same values, and
// vemx reads the peer's bytes as the same values. The samples hold what a layout gets wrong: empty strings and
// sequences, strings of 0 to 4 bytes before 4- and 8-byte fields (alignment), NaN and infinities, byte
// sequences of odd length. Each value crosses as JSON that must name every field of the ROS definition and
// no other (the peer refuses anything else), so the comparison covers every field.

#include "cdr.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/dds_loopback.hpp"
#include "../support/sample_arena.hpp"
#include "action.hpp"
#include "messages.hpp"

namespace vemx::ros2 {
namespace {

using nlohmann::json;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// --- the values as JSON, field by field as ROS 2 names them ------------------------------------------------

json real(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  return v;
}
json text(const char* s) { return text_of(s); }
template <typename Seq, typename F>
json seq(const Seq& s, F&& each) {
  json out = json::array();
  for (std::uint32_t i = 0; i < s._length; ++i) out.push_back(each(s._buffer[i]));
  return out;
}
template <typename V>
json plain(const V& v) {
  return v;
}
json reals(const double* v, int n) {
  json out = json::array();
  for (int i = 0; i < n; ++i) out.push_back(real(v[i]));
  return out;
}
json real32(float v) { return real(double(v)); }

json to_json(const msg::Time& t) { return {{"sec", t.sec}, {"nanosec", t.nanosec}}; }
json to_json(const msg::Duration& t) { return {{"sec", t.sec}, {"nanosec", t.nanosec}}; }
json to_json(const msg::Header& h) { return {{"stamp", to_json(h.stamp)}, {"frame_id", text(h.frame_id)}}; }
json to_json(const msg::Vector3& v) { return {{"x", real(v.x)}, {"y", real(v.y)}, {"z", real(v.z)}}; }
json to_json(const msg::Point& v) { return {{"x", real(v.x)}, {"y", real(v.y)}, {"z", real(v.z)}}; }
json to_json(const msg::Quaternion& q) { return {{"x", real(q.x)}, {"y", real(q.y)}, {"z", real(q.z)}, {"w", real(q.w)}}; }
json to_json(const msg::Pose& p) { return {{"position", to_json(p.position)}, {"orientation", to_json(p.orientation)}}; }
json to_json(const msg::PoseWithCovariance& p) { return {{"pose", to_json(p.pose)}, {"covariance", reals(p.covariance, 36)}}; }
json to_json(const msg::PoseStamped& p) { return {{"header", to_json(p.header)}, {"pose", to_json(p.pose)}}; }
json to_json(const msg::Twist& t) { return {{"linear", to_json(t.linear)}, {"angular", to_json(t.angular)}}; }
json to_json(const msg::TwistWithCovariance& t) { return {{"twist", to_json(t.twist)}, {"covariance", reals(t.covariance, 36)}}; }
json to_json(const msg::TwistStamped& t) { return {{"header", to_json(t.header)}, {"twist", to_json(t.twist)}}; }
json to_json(const msg::Transform& t) { return {{"translation", to_json(t.translation)}, {"rotation", to_json(t.rotation)}}; }
json to_json(const msg::TransformStamped& t) {
  return {{"header", to_json(t.header)}, {"child_frame_id", text(t.child_frame_id)}, {"transform", to_json(t.transform)}};
}
json to_json(const msg::TFMessage& m) {
  return {{"transforms", seq(m.transforms, [](const msg::TransformStamped& t) { return to_json(t); })}};
}
json to_json(const msg::LaserScan& m) {
  return {{"header", to_json(m.header)},
          {"angle_min", real32(m.angle_min)},
          {"angle_max", real32(m.angle_max)},
          {"angle_increment", real32(m.angle_increment)},
          {"time_increment", real32(m.time_increment)},
          {"scan_time", real32(m.scan_time)},
          {"range_min", real32(m.range_min)},
          {"range_max", real32(m.range_max)},
          {"ranges", seq(m.ranges, real32)},
          {"intensities", seq(m.intensities, real32)}};
}
json to_json(const msg::Image& m) {
  return {{"header", to_json(m.header)},
          {"height", m.height},
          {"width", m.width},
          {"encoding", text(m.encoding)},
          {"is_bigendian", m.is_bigendian},
          {"step", m.step},
          {"data", seq(m.data, plain<std::uint8_t>)}};
}
json to_json(const msg::CompressedImage& m) {
  return {{"header", to_json(m.header)}, {"format", text(m.format)}, {"data", seq(m.data, plain<std::uint8_t>)}};
}
json to_json(const msg::Odometry& m) {
  return {{"header", to_json(m.header)}, {"child_frame_id", text(m.child_frame_id)}, {"pose", to_json(m.pose)}, {"twist", to_json(m.twist)}};
}
json to_json(const msg::MapMetaData& m) {
  return {{"map_load_time", to_json(m.map_load_time)},
          {"resolution", real32(m.resolution)},
          {"width", m.width},
          {"height", m.height},
          {"origin", to_json(m.origin)}};
}
json to_json(const msg::OccupancyGrid& m) {
  return {{"header", to_json(m.header)}, {"info", to_json(m.info)}, {"data", seq(m.data, plain<std::int8_t>)}};
}
json to_json(const msg::Path& m) {
  return {{"header", to_json(m.header)}, {"poses", seq(m.poses, [](const msg::PoseStamped& p) { return to_json(p); })}};
}
json to_json(const msg::Clock& m) { return {{"clock", to_json(m.clock)}}; }
json to_json(const msg::Float32& m) { return {{"data", real32(m.data)}}; }
json to_json(const msg::ColorRGBA& c) { return {{"r", real32(c.r)}, {"g", real32(c.g)}, {"b", real32(c.b)}, {"a", real32(c.a)}}; }
json to_json(const msg::UVCoordinate& c) { return {{"u", real32(c.u)}, {"v", real32(c.v)}}; }
json to_json(const msg::MeshFile& m) { return {{"filename", text(m.filename)}, {"data", seq(m.data, plain<std::uint8_t>)}}; }
json to_json(const msg::Marker& m) {
  return {{"header", to_json(m.header)},
          {"ns", text(m.ns)},
          {"id", m.id},
          {"type", m.type},
          {"action", m.action},
          {"pose", to_json(m.pose)},
          {"scale", to_json(m.scale)},
          {"color", to_json(m.color)},
          {"lifetime", to_json(m.lifetime)},
          {"frame_locked", m.frame_locked},
          {"points", seq(m.points, [](const msg::Point& p) { return to_json(p); })},
          {"colors", seq(m.colors, [](const msg::ColorRGBA& c) { return to_json(c); })},
          {"texture_resource", text(m.texture_resource)},
          {"texture", to_json(m.texture)},
          {"uv_coordinates", seq(m.uv_coordinates, [](const msg::UVCoordinate& c) { return to_json(c); })},
          {"text", text(m.text)},
          {"mesh_resource", text(m.mesh_resource)},
          {"mesh_file", to_json(m.mesh_file)},
          {"mesh_use_embedded_materials", m.mesh_use_embedded_materials}};
}
json to_json(const msg::MarkerArray& m) {
  return {{"markers", seq(m.markers, [](const msg::Marker& x) { return to_json(x); })}};
}

json to_json(const msg::Bool& m) { return {{"data", m.data}}; }
json to_json(const msg::UUID& u) { return {{"uuid", std::vector<int>(u.uuid, u.uuid + 16)}}; }
json to_json(const msg::GoalInfo& g) { return {{"goal_id", to_json(g.goal_id)}, {"stamp", to_json(g.stamp)}}; }
json to_json(const msg::GoalStatus& g) { return {{"goal_info", to_json(g.goal_info)}, {"status", g.status}}; }
json to_json(const msg::GoalStatusArray& m) {
  return {{"status_list", seq(m.status_list, [](const msg::GoalStatus& g) { return to_json(g); })}};
}
/// rmw_cyclonedds_cpp's request header, as the peer takes it: 64-bit numbers as decimal strings.
json to_json(const msg::RequestHeader& h) { return {{"guid", std::to_string(h.guid)}, {"seq", std::to_string(h.seq)}}; }
json to_json(const msg::CancelGoalRequest& m) { return {{"rmw_header", to_json(m.rmw_header)}, {"goal_info", to_json(m.goal_info)}}; }
json to_json(const msg::CancelGoalResponse& m) {
  return {{"rmw_header", to_json(m.rmw_header)},
          {"return_code", m.return_code},
          {"goals_canceling", seq(m.goals_canceling, [](const msg::GoalInfo& g) { return to_json(g); })}};
}
json to_json(const msg::NavigateToPoseGoal& g) { return {{"pose", to_json(g.pose)}, {"behavior_tree", text(g.behavior_tree)}}; }
json to_json(const msg::NavigateToPoseSendGoalRequest& m) {
  return {{"rmw_header", to_json(m.rmw_header)}, {"goal_id", to_json(m.goal_id)}, {"goal", to_json(m.goal)}};
}
json to_json(const msg::NavigateToPoseSendGoalResponse& m) {
  return {{"rmw_header", to_json(m.rmw_header)}, {"accepted", m.accepted}, {"stamp", to_json(m.stamp)}};
}
json to_json(const msg::NavigateToPoseGetResultRequest& m) { return {{"rmw_header", to_json(m.rmw_header)}, {"goal_id", to_json(m.goal_id)}}; }
// std_msgs/Empty has no field in its definition; rosidl's one byte is the struct's only member.
json to_json(const msg::NavigateToPoseGetResultResponse& m) {
  return {{"rmw_header", to_json(m.rmw_header)}, {"status", m.status}, {"result", {{"result", json::object()}}}};
}
json to_json(const msg::NavigateToPoseFeedback& f) {
  return {{"current_pose", to_json(f.current_pose)},
          {"navigation_time", to_json(f.navigation_time)},
          {"estimated_time_remaining", to_json(f.estimated_time_remaining)},
          {"number_of_recoveries", f.number_of_recoveries},
          {"distance_remaining", real32(f.distance_remaining)}};
}
json to_json(const msg::NavigateToPoseFeedbackMessage& m) { return {{"goal_id", to_json(m.goal_id)}, {"feedback", to_json(m.feedback)}}; }

/// The path of the first value that differs ("" when none): numbers compare by value (JSON prints 1.0 as 1).
std::string first_difference(const json& want, const json& got, const std::string& at = "") {
  if (want.is_object() && got.is_object()) {
    for (const auto& [k, v] : want.items()) {
      if (!got.contains(k)) return at + "." + k + " (missing)";
      if (std::string d = first_difference(v, got.at(k), at + "." + k); !d.empty()) return d;
    }
    for (const auto& [k, v] : got.items())
      if (!want.contains(k)) return at + "." + k + " (not expected)";
    return "";
  }
  if (want.is_array() && got.is_array()) {
    if (want.size() != got.size()) return at + " (" + std::to_string(got.size()) + " elements, not " + std::to_string(want.size()) + ")";
    for (std::size_t i = 0; i < want.size(); ++i)
      if (std::string d = first_difference(want[i], got[i], at + "[" + std::to_string(i) + "]"); !d.empty()) return d;
    return "";
  }
  if (want.is_number() && got.is_number())
    return want.get<double>() == got.get<double>() ? "" : at + " (" + got.dump() + ", not " + want.dump() + ")";
  return want == got ? "" : at + " (" + got.dump() + ", not " + want.dump() + ")";
}

std::string hex(const std::vector<std::uint8_t>& bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  for (std::uint8_t b : bytes) s += {kDigits[b >> 4], kDigits[b & 15]};
  return s;
}
std::vector<std::uint8_t> unhex(const std::string& s) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2) out.push_back(std::uint8_t(std::stoi(s.substr(i, 2), nullptr, 16)));
  return out;
}
/// The peer's bytes as Cyclone's serializer ends them: the payload padded with zeros to a multiple of 4 and
/// the padding counted in the two lowest bits of the encapsulation options (DDS-XTypes 1.3's rule for the
/// encapsulation header; CDR readers, the peer's and rmw_cyclonedds_cpp's among them, ignore both). The
/// peer, like rmw_cyclonedds_cpp's own serializer, neither pads nor counts: options 00 00.
std::vector<std::uint8_t> padded_as_cyclone(std::vector<std::uint8_t> bytes) {
  const std::size_t padding = (4 - bytes.size() % 4) % 4;
  bytes.resize(bytes.size() + padding, 0x00);
  if (bytes.size() >= 4) bytes[3] = std::uint8_t(bytes[3] | padding);
  return bytes;
}

/// Where two byte strings first differ, for a failure's message.
std::string where_bytes_differ(const std::vector<std::uint8_t>& mine, const std::vector<std::uint8_t>& peer) {
  std::size_t i = 0;
  while (i < mine.size() && i < peer.size() && mine[i] == peer[i]) ++i;
  return "first difference at byte " + std::to_string(i) + " (vemx " + std::to_string(mine.size()) + " bytes, peer " + std::to_string(peer.size()) +
         ")\n  vemx: " + hex(mine) + "\n  peer: " + hex(peer);
}

// --- the peer: one node process per batch of requests -------------------------------------------------------

class Peer {
 public:
  std::size_t encode(const std::string& type, const json& value) { return add({{"type", type}, {"value", value}}); }
  std::size_t decode(const std::string& type, const std::vector<std::uint8_t>& bytes) { return add({{"type", type}, {"hex", hex(bytes)}}); }
  std::size_t add(const json& request) {
    requests_.push_back(request);
    return requests_.size() - 1;
  }
  /// The answers, one per request in order (each {"hex"}, {"value"} or {"error"}).
  std::vector<json> run() {
    const std::string base = testing::TempDir() + "vemx_cdr_peer_" + testing::UnitTest::GetInstance()->current_test_info()->name();
    {
      std::ofstream in(base + ".in");
      for (const json& r : requests_) in << r.dump() << "\n";
    }
    const std::string command = std::string("'") + VEMX_NODE + "' '" + VEMX_CDR_PEER_SCRIPT + "' '" + VEMX_CDR_PEER_DIR + "' < '" + base +
                                ".in' > '" + base + ".out' 2> '" + base + ".err'";
    const int rc = std::system(command.c_str());
    std::ifstream out(base + ".out"), err(base + ".err");
    std::stringstream errors;
    errors << err.rdbuf();
    if (rc != 0) {
      ADD_FAILURE() << "the CDR peer failed (" << rc << "): " << command << "\n"
                    << errors.str() << "(are its packages installed? ctest runs cdr_peer_setup.sh first)";
      return std::vector<json>(requests_.size(), json{{"error", "the peer failed"}});
    }
    std::vector<json> answers;
    for (std::string line; std::getline(out, line);) answers.push_back(json::parse(line));
    EXPECT_EQ(answers.size(), requests_.size()) << errors.str();
    answers.resize(requests_.size(), json{{"error", "no answer"}});
    return answers;
  }

 private:
  std::vector<json> requests_;
};

// --- samples ---------------------------------------------------------------------------------------------

using Arena = vemx::test::SampleArena;

/// Strings of 0 to 4 bytes: each moves what follows it to another offset modulo 8.
const char* const kLengths[] = {"", "m", "ma", "map", "odom"};

// A sequence of n elements kept by the arena, element i being at(i).
template <typename Seq, typename V, typename F>
Seq filled(Arena& a, std::size_t n, F&& at) {
  std::vector<V> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = at(i);
  return a.seq<Seq>(std::move(v));
}

msg::Header header(Arena& a, const std::string& frame, std::int32_t sec = 1700000000, std::uint32_t nanosec = 123456789) {
  return {{sec, nanosec}, a.str(frame)};
}
// A sample of T with nothing set but its header.
template <typename T, typename... HeaderArgs>
T headed(Arena& a, HeaderArgs&&... header_args) {
  T m{};
  m.header = header(a, std::forward<HeaderArgs>(header_args)...);
  return m;
}

/// Every sample of one type, each against the peer both ways.
template <typename T>
void expect_same_as_peer(int domain, const char* ros_type, const dds_topic_descriptor_t& descriptor, const std::vector<T>& samples) {
  test::use_loopback_dds();
  dds::Participant participant(domain);
  const cdr::Codec<T> codec(participant, descriptor);
  // A writer as ros2_backend makes them (dds.hpp), and a reader of the bytes it sends.
  const dds::Writer<T> writer(participant, descriptor, "rt/vemx_cdr_test", dds::kDefaultQos);
  cdr::RawReader wire(participant, descriptor, "rt/vemx_cdr_test", dds::kDefaultQos);
  Peer peer;
  std::vector<std::vector<std::uint8_t>> mine;
  std::vector<json> values;
  std::vector<std::size_t> encoded, decoded;
  for (const T& s : samples) {
    mine.push_back(codec.to_cdr(s));
    writer.write(s);
    std::vector<std::vector<std::uint8_t>> sent = wire.take();
    for (int tries = 0; sent.empty() && tries < 1000; ++tries) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      sent = wire.take();
    }
    EXPECT_EQ(sent, std::vector<std::vector<std::uint8_t>>{mine.back()}) << "the codec's bytes are not what a writer sends";
    values.push_back(to_json(s));
    encoded.push_back(peer.encode(ros_type, values.back()));
    decoded.push_back(peer.decode(ros_type, mine.back()));
  }
  const std::vector<json> answers = peer.run();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    SCOPED_TRACE(std::string(ros_type) + " sample " + std::to_string(i) + ": " + values[i].dump().substr(0, 400));
    ASSERT_EQ(mine[i][0], 0x00);
    ASSERT_EQ(mine[i][1], 0x01) << "CDR_LE";
    const json& written = answers[encoded[i]];
    ASSERT_TRUE(written.contains("hex")) << written.dump();
    const std::vector<std::uint8_t> theirs = unhex(written.at("hex").get<std::string>());
    ASSERT_GE(theirs.size(), 4u);
    EXPECT_EQ(mine[i], padded_as_cyclone(theirs)) << where_bytes_differ(mine[i], padded_as_cyclone(theirs));
    // What a recording stores (cdr::encode, no participant): the peer's bytes exactly, Cyclone's unpadded.
    const std::vector<std::uint8_t> recorded = cdr::encode(descriptor, &samples[i]);
    EXPECT_EQ(recorded, theirs) << where_bytes_differ(recorded, theirs);
    EXPECT_EQ(first_difference(values[i], to_json(*cdr::Decoded<T>(descriptor, recorded))), "") << "cdr::decode reads a recording differently";

    const json& read = answers[decoded[i]];
    ASSERT_TRUE(read.contains("value")) << read.dump();
    EXPECT_EQ(first_difference(values[i], read.at("value")), "") << "the peer reads vemx's bytes differently";
    EXPECT_EQ(read.value("read_bytes", 0u), theirs.size()) << "the peer read a different length of vemx's bytes than it writes";

    try {
      const cdr::Sample<T> back = codec.from_cdr(theirs);
      EXPECT_EQ(first_difference(values[i], to_json(*back)), "") << "vemx reads the peer's bytes differently";
      EXPECT_EQ(codec.to_cdr(*back), mine[i]) << "vemx's read of the peer's bytes does not write vemx's bytes again";
    } catch (const cdr::CdrError& e) {
      ADD_FAILURE() << "vemx cannot read the peer's bytes: " << e.what();
    }
  }
}

// --- one test per type -----------------------------------------------------------------------------------

TEST(CdrPeer, LaserScan) {
  Arena a;
  std::vector<msg::LaserScan> samples{headed<msg::LaserScan>(a, "")};  // no ranges, no intensities, empty frame
  for (const char* frame : kLengths) {
    auto s = headed<msg::LaserScan>(a, frame);
    s.angle_min = -3.14159274f;
    s.angle_max = 3.14159274f;
    s.angle_increment = 6.28318548f / 4;
    s.time_increment = 1.0f / 1800;
    s.scan_time = 0.2f;
    s.range_min = 0.12f;
    s.range_max = 3.5f;
    s.ranges = a.seq<dds_sequence_float>(std::vector<float>{kNaN, kInf, -kInf, 0.5f, 1e-42f});  // a denormal too
    s.intensities = a.seq<dds_sequence_float>(std::vector<float>{0.0f, 1.0f, kNaN, -0.0f, 3.4028235e38f});
    samples.push_back(s);
  }
  msg::LaserScan lds{};  // the LDS-01's 360 beams, intensities empty
  lds.header = header(a, "base_scan");
  lds.angle_min = 0.0f;
  lds.angle_max = 6.26573181f;
  lds.angle_increment = 0.0174532924f;
  lds.range_min = 0.12f;
  lds.range_max = 3.5f;
  lds.ranges = filled<dds_sequence_float, float>(a, 360, [](std::size_t i) { return i % 7 == 0 ? kInf : 0.12f + 0.01f * float(i); });
  samples.push_back(lds);
  expect_same_as_peer(60, "sensor_msgs/LaserScan", sensor_msgs_msg_dds__LaserScan__desc, samples);
}

TEST(CdrPeer, Image) {
  Arena a;
  std::vector<msg::Image> samples{headed<msg::Image>(a, "")};
  samples[0].encoding = a.str("");
  // Encodings of 0 to 5 bytes before the uint8 is_bigendian and the uint32 step.
  const char* const encodings[] = {"", "8", "16", "mono8", "rgb8", "bgr8"};
  std::uint32_t width = 1;
  for (const char* encoding : encodings) {
    auto m = headed<msg::Image>(a, kLengths[width % 5]);
    m.height = 3;
    m.width = width;
    m.encoding = a.str(encoding);
    m.is_bigendian = std::uint8_t(width % 2);
    m.step = width * 3 + 1;  // a padded row; odd lengths of data: 15, 21, 27, ...
    m.data = filled<dds_sequence_uint8, std::uint8_t>(a, m.step * m.height, [](std::size_t i) { return std::uint8_t(i * 37 + 11); });
    samples.push_back(m);
    width += 2;
  }
  expect_same_as_peer(61, "sensor_msgs/Image", sensor_msgs_msg_dds__Image__desc, samples);
}

TEST(CdrPeer, CompressedImage) {
  Arena a;
  std::vector<msg::CompressedImage> samples;
  for (const char* format : {"", "p", "jpeg", "png", "rgb8; jpeg compressed bgr8"}) {
    for (std::size_t n : {0, 1, 3, 4, 7}) {
      auto m = headed<msg::CompressedImage>(a, "camera_link");
      m.format = a.str(format);
      m.data = filled<dds_sequence_uint8, std::uint8_t>(a, n, [](std::size_t i) { return std::uint8_t(0xff - i); });
      samples.push_back(m);
    }
  }
  expect_same_as_peer(62, "sensor_msgs/CompressedImage", sensor_msgs_msg_dds__CompressedImage__desc, samples);
}

TEST(CdrPeer, Odometry) {
  Arena a;
  std::vector<msg::Odometry> samples;
  int k = 0;
  for (const char* frame : kLengths)
    for (const char* child : kLengths) {  // both strings before the pose's doubles
      auto o = headed<msg::Odometry>(a, frame, -1 - k, std::uint32_t(999999999 - k));
      o.child_frame_id = a.str(child);
      o.pose.pose = {{1.5 + k, -2.25, 0.0}, {0.0, 0.0, std::sin(0.1 * k), std::cos(0.1 * k)}};
      o.twist.twist = {{0.11, 0.0, 0.0}, {0.0, 0.0, -2.84}};
      for (int i = 0; i < 36; ++i) {
        o.pose.covariance[i] = i % 7 == 0 ? 1e-3 * (i + 1) : 0.0;
        o.twist.covariance[i] = -double(i) / 3.0;
      }
      if (k == 3) o.pose.covariance[1] = std::numeric_limits<double>::quiet_NaN();
      if (k == 4) o.twist.covariance[35] = -std::numeric_limits<double>::infinity();
      if (k == 5) o.pose.covariance[2] = std::numeric_limits<double>::denorm_min();
      samples.push_back(o);
      ++k;
    }
  expect_same_as_peer(63, "nav_msgs/Odometry", nav_msgs_msg_dds__Odometry__desc, samples);
}

TEST(CdrPeer, OccupancyGrid) {
  Arena a;
  std::vector<msg::OccupancyGrid> samples{headed<msg::OccupancyGrid>(a, "")};
  samples[0].info.origin.orientation.w = 1.0;
  for (std::uint32_t width : {1u, 3u, 7u, 33u}) {  // odd widths: data of odd length
    auto g = headed<msg::OccupancyGrid>(a, kLengths[width % 5]);
    g.info.map_load_time = {12, 5};
    g.info.resolution = 0.05f;
    g.info.width = width;
    g.info.height = 5;
    g.info.origin = to_pose_msg({-3.2, -1.6, 0.3});
    g.data = filled<dds_sequence_int8, std::int8_t>(a, width * 5, [](std::size_t i) { return std::int8_t(i % 3 == 0 ? -1 : i % 3 == 1 ? 0 : 100); });
    samples.push_back(g);
  }
  expect_same_as_peer(64, "nav_msgs/OccupancyGrid", nav_msgs_msg_dds__OccupancyGrid__desc, samples);
}

TEST(CdrPeer, Path) {
  Arena a;
  std::vector<msg::Path> samples{headed<msg::Path>(a, "map")};
  std::vector<msg::PoseStamped> poses;
  for (int i = 0; i < 5; ++i) poses.push_back({header(a, kLengths[i], i, std::uint32_t(i)), to_pose_msg({0.1 * i, -0.2 * i, 0.3 * i})});
  auto path = headed<msg::Path>(a, "odom");
  path.poses = a.seq<dds_sequence_geometry_msgs_msg_dds__PoseStamped_>(poses);
  samples.push_back(path);
  expect_same_as_peer(65, "nav_msgs/Path", nav_msgs_msg_dds__Path__desc, samples);
}

TEST(CdrPeer, TFMessage) {
  Arena a;
  std::vector<msg::TFMessage> samples;
  samples.push_back(msg::TFMessage{});  // no transforms
  std::vector<msg::TransformStamped> three;
  const char* const parents[] = {"odom", "base_footprint", "base_link"};
  const char* const children[] = {"base_footprint", "base_link", "base_scan"};
  for (int i = 0; i < 3; ++i) {
    auto t = headed<msg::TransformStamped>(a, parents[i], 100 + i);
    t.child_frame_id = a.str(children[i]);
    t.transform = {{0.01 * i, -0.02, 0.172}, yaw_quaternion(0.7 * i)};
    three.push_back(t);
  }
  msg::TFMessage m{};
  m.transforms = a.seq<dds_sequence_geometry_msgs_msg_dds__TransformStamped_>(three);
  samples.push_back(m);
  std::vector<msg::TransformStamped> short_names;  // frame ids of 0..4 bytes before the doubles
  for (int i = 0; i < 5; ++i) {
    auto t = headed<msg::TransformStamped>(a, kLengths[i]);
    t.child_frame_id = a.str(kLengths[4 - i]);
    t.transform = {{1.0, 2.0, 3.0}, {0.0, 0.0, 0.0, 1.0}};
    short_names.push_back(t);
  }
  m.transforms = a.seq<dds_sequence_geometry_msgs_msg_dds__TransformStamped_>(short_names);
  samples.push_back(m);
  expect_same_as_peer(66, "tf2_msgs/TFMessage", tf2_msgs_msg_dds__TFMessage__desc, samples);
}

TEST(CdrPeer, Clock) {
  std::vector<msg::Clock> samples = {msg::Clock{{0, 0}}, msg::Clock{{1, 999999999}}, msg::Clock{{-5, 7}},
                                     msg::Clock{{std::numeric_limits<std::int32_t>::max(), 4294967295u}}};
  expect_same_as_peer(67, "rosgraph_msgs/Clock", rosgraph_msgs_msg_dds__Clock__desc, samples);
}

TEST(CdrPeer, Twist) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  std::vector<msg::Twist> samples = {msg::Twist{}, msg::Twist{{0.11, 0.0, 0.0}, {0.0, 0.0, 2.84}},
                                     msg::Twist{{-0.0, 1e-310, std::numeric_limits<double>::max()}, {nan, inf, -inf}}};
  expect_same_as_peer(68, "geometry_msgs/Twist", geometry_msgs_msg_dds__Twist__desc, samples);
}

TEST(CdrPeer, TwistStamped) {
  Arena a;
  std::vector<msg::TwistStamped> samples;
  for (const char* frame : kLengths) samples.push_back({header(a, frame), {{0.1, 0.0, 0.0}, {0.0, 0.0, -0.5}}});
  expect_same_as_peer(69, "geometry_msgs/TwistStamped", geometry_msgs_msg_dds__TwistStamped__desc, samples);
}

TEST(CdrPeer, PoseStamped) {
  Arena a;
  std::vector<msg::PoseStamped> samples;
  for (const char* frame : kLengths) samples.push_back({header(a, frame), to_pose_msg({1.25, -7.5, 3.0})});
  expect_same_as_peer(70, "geometry_msgs/PoseStamped", geometry_msgs_msg_dds__PoseStamped__desc, samples);
}

TEST(CdrPeer, Float32) {
  std::vector<msg::Float32> samples = {{0.0f}, {-0.0f}, {0.954f}, {kNaN}, {kInf}, {-kInf}, {1e-45f}, {-3.4028235e38f}};
  expect_same_as_peer(71, "std_msgs/Float32", std_msgs_msg_dds__Float32__desc, samples);
}

TEST(CdrPeer, MarkerArray) {
  Arena a;
  std::vector<msg::MarkerArray> samples;
  samples.push_back(msg::MarkerArray{});  // no markers
  std::vector<msg::Marker> markers(2);
  for (int i = 0; i < 2; ++i) {
    msg::Marker& m = markers[i];
    m.header = header(a, kLengths[3 + i]);
    m.ns = a.str(kLengths[1 + i]);
    m.id = i - 1;
    m.type = i == 0 ? 8 : 2;  // POINTS, SPHERE
    m.action = 0;
    m.pose = to_pose_msg({0.5 * i, 1.0, 0.0});
    m.scale = {0.25, 0.25, 0.25};
    m.color = {1.0f, 0.6f, 0.6f, 0.9f};
    m.lifetime = {2, 500000000};
    m.frame_locked = i == 1;
    std::vector<msg::Point> points;
    std::vector<msg::ColorRGBA> colors;
    for (int p = 0; p < 2 + i; ++p) {
      points.push_back({0.1 * p, 0.2 * p, 0.0});
      colors.push_back({float(p) / 3, 0.5f, 0.25f, 1.0f});
    }
    if (i == 1) {
      points[1].z = std::numeric_limits<double>::infinity();
      points[2].z = std::numeric_limits<double>::quiet_NaN();
    }
    m.points = a.seq<dds_sequence_geometry_msgs_msg_dds__Point_>(points);
    m.colors = a.seq<dds_sequence_std_msgs_msg_dds__ColorRGBA_>(colors);
    m.texture_resource = a.str(i == 0 ? "" : "embedded://tex");
    m.texture.header = header(a, kLengths[i]);
    m.texture.format = a.str(i == 0 ? "" : "png");
    m.texture.data = a.seq<dds_sequence_uint8>(std::vector<std::uint8_t>(i == 0 ? 0 : 3, 0x89));
    m.uv_coordinates = a.seq<dds_sequence_visualization_msgs_msg_dds__UVCoordinate_>(
        i == 0 ? std::vector<msg::UVCoordinate>{} : std::vector<msg::UVCoordinate>{{0.0f, 1.0f}, {0.5f, kNaN}, {1.0f, 0.0f}});
    m.text = a.str(i == 0 ? "frontier" : "");
    m.mesh_resource = a.str(i == 0 ? "" : "package://m.dae");
    m.mesh_file.filename = a.str(kLengths[2 * i]);
    m.mesh_file.data = a.seq<dds_sequence_uint8>(std::vector<std::uint8_t>(i == 0 ? 0 : 5, 0x42));
    m.mesh_use_embedded_materials = i == 1;
  }
  msg::MarkerArray two{};
  two.markers = a.seq<dds_sequence_visualization_msgs_msg_dds__Marker_>(markers);
  samples.push_back(two);
  expect_same_as_peer(72, "visualization_msgs/MarkerArray", visualization_msgs_msg_dds__MarkerArray__desc, samples);
}

// --- the action's types: NavigateToPose's services (each after the request header), feedback and status -----

msg::UUID goal_id(std::uint8_t first) {
  msg::UUID u{};
  for (std::uint8_t i = 0; i < 16; ++i) u.uuid[i] = std::uint8_t(first + 17 * i);
  return u;
}
/// A service's requests and replies, each against the peer both ways: `ros_service` is the type's ROS name
/// before "_Request" and "_Response".
template <typename S>
void expect_service_same_as_peer(int domain, const std::string& ros_service, const S& service, const std::vector<typename S::Request>& requests,
                                 const std::vector<typename S::Reply>& replies) {
  expect_same_as_peer(domain, (ros_service + "_Request").c_str(), service.request_type, requests);
  expect_same_as_peer(domain, (ros_service + "_Response").c_str(), service.reply_type, replies);
}

/// A service sample with nothing set but its request header, value-initialised (Cyclone puts a struct's
/// padding on the wire: it must be zero for the bytes to compare).
template <typename T>
T with_header(const msg::RequestHeader& h) {
  T m{};
  m.rmw_header = h;
  return m;
}
/// Headers with every byte of the guid and the sequence number in use: a swapped or truncated field shows.
const msg::RequestHeader kHeaders[] = {
    {0, 0}, {0x0102030405060708ull, 1}, {0xfedcba9876543210ull, -2}, {~0ull, std::numeric_limits<std::int64_t>::max()}};

TEST(CdrPeer, Bool) {
  std::vector<msg::Bool> samples = {{false}, {true}};
  expect_same_as_peer(75, "std_msgs/Bool", std_msgs_msg_dds__Bool__desc, samples);
}

TEST(CdrPeer, GoalStatusArray) {
  Arena a;
  std::vector<msg::GoalStatusArray> samples{msg::GoalStatusArray{}};
  std::vector<msg::GoalStatus> list;
  for (std::int8_t status = 0; status <= 6; ++status) {
    msg::GoalStatus g{};  // value-initialised: the padding after `status` is zero, as every sample's here
    g.goal_info = {goal_id(std::uint8_t(status)), {1700000000 + status, 999999999u}};
    g.status = status;
    list.push_back(g);
  }
  samples.push_back({a.seq<dds_sequence_action_msgs_msg_dds__GoalStatus_>(list)});
  expect_same_as_peer(76, "action_msgs/GoalStatusArray", action_msgs_msg_dds__GoalStatusArray__desc, samples);
}

TEST(CdrPeer, CancelGoal) {
  Arena a;
  std::vector<msg::CancelGoalRequest> requests;
  std::vector<msg::CancelGoalResponse> responses;
  for (std::size_t i = 0; i < std::size(kHeaders); ++i) {
    auto request = with_header<msg::CancelGoalRequest>(kHeaders[i]);
    request.goal_info = {i == 0 ? msg::UUID{} : goal_id(std::uint8_t(i)), {std::int32_t(i), std::uint32_t(i * 7)}};
    requests.push_back(request);
    std::vector<msg::GoalInfo> canceling(i, msg::GoalInfo{goal_id(std::uint8_t(40 + i)), {5, 6}});
    auto response = with_header<msg::CancelGoalResponse>(kHeaders[i]);
    response.return_code = std::int8_t(i);
    response.goals_canceling = a.seq<dds_sequence_action_msgs_msg_dds__GoalInfo_>(canceling);
    responses.push_back(response);
  }
  expect_service_same_as_peer(77, "action_msgs/CancelGoal", action::kCancelGoal, requests, responses);
}

TEST(CdrPeer, NavigateToPoseSendGoal) {
  Arena a;
  std::vector<msg::NavigateToPoseSendGoalRequest> requests;
  std::vector<msg::NavigateToPoseSendGoalResponse> responses;
  for (std::size_t i = 0; i < std::size(kLengths); ++i) {
    auto r = with_header<msg::NavigateToPoseSendGoalRequest>(kHeaders[i % std::size(kHeaders)]);
    r.goal_id = goal_id(std::uint8_t(i));
    r.goal.pose = {header(a, kLengths[i]), to_pose_msg({1.5 * double(i), -2.25, 0.5 - double(i)})};
    r.goal.behavior_tree = a.str(kLengths[(i + 2) % std::size(kLengths)]);
    requests.push_back(r);
    auto response = with_header<msg::NavigateToPoseSendGoalResponse>(kHeaders[i % std::size(kHeaders)]);
    response.accepted = i % 2 == 1;
    response.stamp = {std::int32_t(i), std::uint32_t(999999999 - i)};
    responses.push_back(response);
  }
  expect_service_same_as_peer(78, "nav2_msgs/NavigateToPose_SendGoal", action::kSendGoal, requests, responses);
}

TEST(CdrPeer, NavigateToPoseGetResult) {
  std::vector<msg::NavigateToPoseGetResultRequest> requests;
  std::vector<msg::NavigateToPoseGetResultResponse> responses;
  for (std::size_t i = 0; i < std::size(kHeaders); ++i) {
    requests.push_back({kHeaders[i], goal_id(std::uint8_t(3 * i))});
    auto response = with_header<msg::NavigateToPoseGetResultResponse>(kHeaders[i]);
    response.status = std::int8_t(i + 3);  // CANCELING .. ABORTED
    responses.push_back(response);
  }
  expect_service_same_as_peer(79, "nav2_msgs/NavigateToPose_GetResult", action::kGetResult, requests, responses);
}

TEST(CdrPeer, NavigateToPoseFeedbackMessage) {
  Arena a;
  std::vector<msg::NavigateToPoseFeedbackMessage> samples;
  const float distances[] = {0.0f, 3.25f, kInf, kNaN, 1e-45f};
  for (std::size_t i = 0; i < std::size(kLengths); ++i) {
    msg::NavigateToPoseFeedbackMessage m{};
    m.goal_id = goal_id(std::uint8_t(9 * i));
    m.feedback.current_pose = {header(a, kLengths[i]), to_pose_msg({0.25, double(i), -1.0})};
    m.feedback.navigation_time = {std::int32_t(i), 500000000u};
    m.feedback.estimated_time_remaining = {-std::int32_t(i), 1u};
    m.feedback.number_of_recoveries = std::int16_t(i == 4 ? -32768 : std::int16_t(i));
    m.feedback.distance_remaining = distances[i];
    samples.push_back(m);
  }
  expect_same_as_peer(80, "nav2_msgs/NavigateToPose_FeedbackMessage", nav2_msgs_action_dds__NavigateToPose_FeedbackMessage__desc, samples);
}

TEST(CdrPeer, TheRequestHeaderIsTheFirstSixteenBytesAfterTheEncapsulation) {
  // Read the other way round: a request the peer wrote, taken apart by hand as rmw_cyclonedds_cpp reads it.
  Peer peer;
  const msg::RequestHeader h = kHeaders[2];
  peer.encode("nav2_msgs/NavigateToPose_GetResult_Request", {{"rmw_header", to_json(h)}, {"goal_id", to_json(goal_id(1))}});
  const std::vector<json> answers = peer.run();
  ASSERT_TRUE(answers[0].contains("hex")) << answers[0].dump();
  const std::vector<std::uint8_t> b = unhex(answers[0].at("hex").get<std::string>());
  ASSERT_EQ(b.size(), 4u + 16u + 16u);
  std::uint64_t guid = 0;
  std::int64_t seq_number = 0;
  std::memcpy(&guid, b.data() + 4, 8);
  std::memcpy(&seq_number, b.data() + 12, 8);
  EXPECT_EQ(guid, h.guid);
  EXPECT_EQ(seq_number, h.seq);
  EXPECT_EQ(b[20], 1) << "the goal's id follows the header";
}

// --- the definitions and the codec's refusals ------------------------------------------------------------

TEST(CdrPeer, TheTypesUsedAreTheSameInHumbleAndJazzy) {
  Peer peer;
  const json types = {"sensor_msgs/LaserScan",
                      "sensor_msgs/Image",
                      "sensor_msgs/CompressedImage",
                      "nav_msgs/Odometry",
                      "nav_msgs/OccupancyGrid",
                      "nav_msgs/Path",
                      "tf2_msgs/TFMessage",
                      "rosgraph_msgs/Clock",
                      "geometry_msgs/Twist",
                      "geometry_msgs/TwistStamped",
                      "geometry_msgs/PoseStamped",
                      "std_msgs/Float32",
                      "visualization_msgs/Marker",
                      "visualization_msgs/MarkerArray",
                      "std_msgs/Bool",
                      "action_msgs/GoalStatusArray"};
  peer.add({{"distro_diff", types}});
  const std::vector<json> answers = peer.run();
  ASSERT_TRUE(answers[0].contains("differ")) << answers[0].dump();
  EXPECT_EQ(answers[0].at("differ"), json::array()) << "these types' fields differ between Humble and Jazzy";
}

TEST(CdrPeer, ThePeerRefusesAValueMissingAFieldOrWithAnUnknownOne) {
  Peer peer;
  peer.add({{"type", "std_msgs/Float32"}, {"value", json::object()}});
  peer.add({{"type", "std_msgs/Float32"}, {"value", {{"data", 1.0}, {"extra", 2}}}});
  const std::vector<json> answers = peer.run();
  EXPECT_NE(answers[0].value("error", std::string()).find("data: missing"), std::string::npos) << answers[0].dump();
  EXPECT_NE(answers[1].value("error", std::string()).find("extra: no such field"), std::string::npos) << answers[1].dump();
}

TEST(Cdr, BytesThatAreNotTheTypeAreRefused) {
  test::use_loopback_dds();
  dds::Participant participant(73);
  const cdr::Codec<msg::LaserScan> scans(participant, sensor_msgs_msg_dds__LaserScan__desc);
  Arena a;
  auto s = headed<msg::LaserScan>(a, "base_scan");
  s.ranges = a.seq<dds_sequence_float>(std::vector<float>{1.0f, 2.0f, 3.0f});
  std::vector<std::uint8_t> bytes = scans.to_cdr(s);
  EXPECT_EQ(scans.from_cdr(bytes)->ranges._length, 3u);

  const std::vector<std::uint8_t> truncated(bytes.begin(), bytes.end() - 6);
  EXPECT_THROW(scans.from_cdr(truncated), cdr::CdrError);
  EXPECT_THROW(scans.from_cdr(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 3)), cdr::CdrError);
  std::vector<std::uint8_t> xcdr2 = bytes;
  xcdr2[1] = 0x07;  // PLAIN_CDR2_LE: not what a ROS 2 peer sends
  EXPECT_THROW(scans.from_cdr(xcdr2), cdr::CdrError);
  std::vector<std::uint8_t> long_sequence = bytes;
  // The ranges' length (after the header's stamp, frame id "base_scan" padded to 4, and 7 floats) past the end.
  const std::size_t at = 4 + 8 + 4 + 12 + 7 * 4;
  ASSERT_EQ(long_sequence[at], 3u);
  long_sequence[at] = 200;
  EXPECT_THROW(scans.from_cdr(long_sequence), cdr::CdrError);

  // cdr::decode, which reads recordings without a participant, refuses the same bytes.
  const auto decode = [](const std::vector<std::uint8_t>& b) { return cdr::Decoded<msg::LaserScan>(sensor_msgs_msg_dds__LaserScan__desc, b); };
  EXPECT_EQ(decode(bytes)->ranges._length, 3u);
  EXPECT_THROW(decode(truncated), cdr::CdrError);
  EXPECT_THROW(decode(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 3)), cdr::CdrError);
  EXPECT_THROW(decode(xcdr2), cdr::CdrError);
  EXPECT_THROW(decode(long_sequence), cdr::CdrError);
}

TEST(Cdr, ADescriptorOfAnotherTypeIsRefused) {
  test::use_loopback_dds();
  dds::Participant participant(74);
  EXPECT_THROW(cdr::Codec<msg::LaserScan>(participant, std_msgs_msg_dds__Float32__desc), std::invalid_argument);
}

}  // namespace
}  // namespace vemx::ros2
