#pragma once
// The robot's peer for tests that drive a live Ros2Robot by hand: raw writers (dds.hpp's, of the idlc types)
// of the topics a TurtleBot3 publishes, messages built field by field, and send(), which waits until the
// robot has taken each message so that none is lost to a reader's history and every count is exact.

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "dds.hpp"
#include "messages.hpp"
#include "sample_arena.hpp"
#include "vemx/ros2_backend/ros2_robot.hpp"

namespace vemx::ros2::raw_peer {

constexpr int kBeams = 360;
constexpr int kSide = 32;  // the camera's frames, as the robot is asked for them

using Arena = vemx::test::SampleArena;

/// The robot's peer: raw writers of the topics a TurtleBot3 publishes.
struct RawPublisher {
  explicit RawPublisher(int domain)
      : participant(domain),
        scan(participant, sensor_msgs_msg_dds__LaserScan__desc, "rt/scan", dds::kSensorQos),
        odom(participant, nav_msgs_msg_dds__Odometry__desc, "rt/odom", dds::kSensorQos),
        image(participant, sensor_msgs_msg_dds__Image__desc, "rt/camera/image_raw", dds::kSensorQos),
        compressed_image(participant, sensor_msgs_msg_dds__CompressedImage__desc, "rt/camera/image_raw/compressed", dds::kSensorQos),
        tf(participant, tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", dds::Qos{true, false, 100}),
        clock(participant, rosgraph_msgs_msg_dds__Clock__desc, "rt/clock", dds::kDefaultQos) {}
  dds::Participant participant;
  dds::Writer<msg::LaserScan> scan;
  dds::Writer<msg::Odometry> odom;
  dds::Writer<msg::Image> image;
  dds::Writer<msg::CompressedImage> compressed_image;
  dds::Writer<msg::TFMessage> tf;
  dds::Writer<msg::Clock> clock;
};

/// How many messages the robot has heard on `topic` ("/scan").
inline std::uint64_t heard(const Ros2Robot& robot, const std::string& topic) {
  for (const auto& t : robot.describe().topics)
    if (t.name == topic) return t.messages;
  return 0;
}

/// Writes `m` and waits until the robot has taken it (counted it, used or refused).
template <typename T>
void send(const dds::Writer<T>& writer, const T& m, const Ros2Robot& robot, const std::string& topic) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (writer.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const std::uint64_t before = heard(robot, topic);
  writer.write(m);
  while (heard(robot, topic) == before && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_EQ(heard(robot, topic), before + 1) << "the robot did not take a message on " << topic;
}

inline msg::Header header(Arena& a, const std::string& frame) { return {dds::to_time(1700000000.5), a.str(frame)}; }

/// TurtleBot3's LDS-01: 360 beams from 0 to 359 degrees, here in the base frame, every range `range_m`.
inline msg::LaserScan scan(Arena& a, float range_m, const std::string& frame = "base_link", int beams = kBeams) {
  msg::LaserScan s{};
  s.header = header(a, frame);
  s.angle_min = 0.0f;
  s.angle_increment = float(2 * M_PI / kBeams);
  s.angle_max = s.angle_increment * float(kBeams - 1);
  s.range_min = 0.12f;
  s.range_max = 3.5f;
  s.scan_time = 0.2f;
  s.ranges = a.seq<dds_sequence_float>(std::vector<float>(std::size_t(beams), range_m));
  return s;
}

inline msg::Odometry odom(Arena& a, double x, double y, double yaw, const std::string& frame = "odom", const std::string& child = "base_link") {
  msg::Odometry o{};
  o.header = header(a, frame);
  o.child_frame_id = a.str(child);
  o.pose.pose = to_pose_msg({x, y, yaw});
  o.twist.twist.linear.x = 0.05;
  return o;
}

/// A mono8 frame of the camera's size, every pixel `value`.
inline msg::Image image(Arena& a, std::uint8_t value, const std::string& encoding = "mono8", std::uint32_t step = kSide,
                        std::size_t bytes = kSide * kSide) {
  msg::Image m{};
  m.header = header(a, "camera_link");
  m.height = m.width = kSide;
  m.encoding = a.str(encoding);
  m.step = step;
  m.data = a.seq<dds_sequence_uint8>(std::vector<std::uint8_t>(bytes, value));
  return m;
}

inline msg::TransformStamped transform(Arena& a, const std::string& parent, const std::string& child, double x, msg::Quaternion q = {0, 0, 0, 1}) {
  msg::TransformStamped t{};
  t.header = header(a, parent);
  t.child_frame_id = a.str(child);
  t.transform = {{x, 0.0, 0.0}, q};
  return t;
}

inline msg::TFMessage tf_message(Arena& a, std::vector<msg::TransformStamped> transforms) {
  return {a.seq<dds_sequence_geometry_msgs_msg_dds__TransformStamped_>(std::move(transforms))};
}

inline Ros2Config config(int domain) {
  Ros2Config c;
  c.domain_id = domain;
  c.sensor_timeout_s = 20.0;  // the watchdog is not what is tested; a slow machine must not trip it
  c.connect_timeout_s = 5.0;
  return c;
}

}  // namespace vemx::ros2::raw_peer
