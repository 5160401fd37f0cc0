// Bad input to a live Ros2Robot, each message counted by a reason that names its field, logged with it and
// survived: a raw publisher (dds.hpp's writers of the idlc types) on a loopback DDS domain of the test's own
// sends bad messages among good ones; the robot refuses exactly the bad ones, goes on using the good ones
// that follow, and raises no fault. Each message is sent once the robot has taken the one before, so that
// no sample is lost to a reader's history and every count is exact.

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../support/dds_loopback.hpp"
#include "../support/ros2_raw_peer.hpp"
#include "dds.hpp"
#include "messages.hpp"
#include "vemx/ros2_backend/ros2_robot.hpp"

namespace vemx::ros2 {
namespace {

using namespace raw_peer;

/// The warnings logged while it lives (the default logger's, where Ros2Robot logs).
class LogCapture {
 public:
  LogCapture() : sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000)) { spdlog::default_logger()->sinks().push_back(sink_); }
  ~LogCapture() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  /// How many lines logged contain `text`.
  int count(const std::string& text) const {
    int n = 0;
    for (const std::string& line : sink_->last_formatted())
      if (line.find(text) != std::string::npos) ++n;
    return n;
  }

 private:
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

/// A robot that has heard one good scan, odometry and frame.
struct Fixture {
  explicit Fixture(int domain) : peer((test::use_loopback_dds(), domain)), robot(config(domain), CameraRequest{true, kSide, kSide, 1}) {
    send(peer.scan, scan(a, 1.0f), robot, "/scan");
    send(peer.odom, odom(a, 0.5, 0.25, 0.1), robot, "/odom");
    send(peer.image, image(a, 10), robot, "/camera/image_raw");
    robot.wait_for_sensors();
  }
  Arena a;
  RawPublisher peer;
  Ros2Robot robot;
};

/// The rejections counted: exactly one reason contains each of `expected`'s texts, with its count, and none
/// other; each reason logged once (the first of each is logged, then every 100th).
void expect_rejected(const Ros2Robot& robot, const LogCapture& log, const std::map<std::string, std::uint64_t>& expected) {
  const std::map<std::string, std::uint64_t> rejected = robot.describe().rejected;
  std::map<std::string, int> matched;
  for (const auto& [reason, count] : rejected) {
    int hits = 0;
    for (const auto& [text, n] : expected)
      if (reason.find(text) != std::string::npos) {
        ++hits;
        ++matched[text];
        EXPECT_EQ(count, n) << "'" << reason << "'";
      }
    EXPECT_EQ(hits, 1) << "'" << reason << "' (" << count << ") is not one of the reasons expected";
    EXPECT_EQ(log.count(reason), 1) << "'" << reason << "' is not logged once";
  }
  for (const auto& [text, n] : expected) EXPECT_EQ(matched[text], 1) << "no one reason with '" << text << "' (" << n << " expected)";
}

void expect_ranges(const robot::Observation& obs, float range_m) {
  ASSERT_EQ(obs.scan.ranges_m.size(), std::size_t(kBeams));
  for (float r : obs.scan.ranges_m) ASSERT_EQ(r, range_m);
}

void expect_pixels(const robot::Observation& obs, std::uint8_t value) {
  ASSERT_EQ(obs.image.width, kSide);
  ASSERT_EQ(obs.image.height, kSide);
  ASSERT_EQ(obs.image.channels, 1);
  for (std::uint8_t p : obs.image.pixels) ASSERT_EQ(p, value);
}

TEST(BadInput, EachIsCountedByItsFieldLoggedAndSurvived) {
  const LogCapture log;
  Fixture f(80);
  Arena& a = f.a;
  Ros2Robot& robot = f.robot;
  RawPublisher& peer = f.peer;

  // Scans: 3 whose range count disagrees with their angles, 2 from a frame tf does not connect to the base.
  for (int beams : {kBeams - 1, kBeams + 1, kBeams - 1}) {
    send(peer.scan, scan(a, 2.0f, "base_link", beams), robot, "/scan");
    expect_ranges(robot.observe(), 1.0f);  // the last good scan stands
  }
  send(peer.scan, scan(a, 1.5f), robot, "/scan");
  expect_ranges(robot.observe(), 1.5f);  // a good one after the bad is used
  for (int i = 0; i < 2; ++i) send(peer.scan, scan(a, 2.5f, "laser_nowhere"), robot, "/scan");
  expect_ranges(robot.observe(), 1.5f);

  // Images: 2 of an unknown encoding, 2 whose step is shorter than a row, 1 whose data is not step x height.
  for (const char* encoding : {"yuv422", "16UC1"}) send(peer.image, image(a, 200, encoding), robot, "/camera/image_raw");
  for (int i = 0; i < 2; ++i) send(peer.image, image(a, 200, "mono8", kSide / 2, kSide * kSide / 2), robot, "/camera/image_raw");
  send(peer.image, image(a, 200, "mono8", kSide, kSide * kSide - 1), robot, "/camera/image_raw");
  EXPECT_TRUE(robot.observe().image.pixels.empty());  // no new frame: each frame is observed once, and the bad gave none
  send(peer.image, image(a, 77), robot, "/camera/image_raw");
  expect_pixels(robot.observe(), 77);

  // Odometry: 3 with a quaternion of norm 2, 2 in the wrong frame.
  for (int i = 0; i < 3; ++i) {
    msg::Odometry o = odom(a, 9.0, 9.0, 0.0);
    o.pose.pose.orientation = {0.0, 0.0, 0.0, 2.0};
    send(peer.odom, o, robot, "/odom");
  }
  for (int i = 0; i < 2; ++i) send(peer.odom, odom(a, 9.0, 9.0, 0.0, "map"), robot, "/odom");
  robot::Observation obs = robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 0.5);
  EXPECT_DOUBLE_EQ(obs.odom_pose.y_m, 0.25);
  send(peer.odom, odom(a, -1.25, 2.0, -0.5), robot, "/odom");
  obs = robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, -1.25);
  EXPECT_DOUBLE_EQ(obs.odom_pose.y_m, 2.0);
  EXPECT_NEAR(obs.odom_pose.yaw_rad, -0.5, 1e-12);

  // tf: a -> b, then 2 messages whose b -> a would make a loop, 1 frame its own parent.
  send(peer.tf, tf_message(a, {transform(a, "a", "b", 1.0)}), robot, "/tf");
  for (int i = 0; i < 2; ++i) send(peer.tf, tf_message(a, {transform(a, "b", "a", 1.0)}), robot, "/tf");
  send(peer.tf, tf_message(a, {transform(a, "c", "c", 1.0)}), robot, "/tf");

  // Good ones after all of it are used.
  send(peer.scan, scan(a, 3.0f), robot, "/scan");
  send(peer.image, image(a, 150), robot, "/camera/image_raw");
  send(peer.odom, odom(a, 4.0, -3.0, 1.0), robot, "/odom");
  obs = robot.observe();
  expect_ranges(obs, 3.0f);
  expect_pixels(obs, 150);
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 4.0);
  EXPECT_DOUBLE_EQ(obs.odom_pose.y_m, -3.0);
  EXPECT_FALSE(robot.fault());

  expect_rejected(robot, log,
                  {{"scan: ranges:", 3},
                   {"scan: header.frame_id", 2},
                   {"image: encoding:", 2},
                   {"image: step:", 2},
                   {"image: data:", 1},
                   {"odom: pose.pose.orientation: not a unit quaternion", 3},
                   {"odom: header.frame_id", 2},
                   {"tf: transforms: a transform that makes a loop", 2},
                   {"tf: transforms: a frame that is its own parent", 1}});
  // The log says what was received.
  EXPECT_EQ(log.count("(359 ranges where they give 360)"), 1);
  EXPECT_EQ(log.count("('laser_nowhere')"), 1);
  EXPECT_EQ(log.count("('yuv422')"), 1);
  EXPECT_EQ(log.count("(norm 2.000000)"), 1);
  EXPECT_EQ(log.count("(b -> a (a is an ancestor of b))"), 1);
}

TEST(BadInput, TheSameFaultWithOtherValuesIsOneReason) {
  // A driver whose quaternions drift off unit length, each by another amount, or whose scans come with ever
  // other beam counts: one reason each, counted and logged once, not one per value.
  const LogCapture log;
  Fixture f(81);
  for (double w : {1.5, 2.0, 2.5, 3.0}) {
    msg::Odometry o = odom(f.a, 9.0, 9.0, 0.0);
    o.pose.pose.orientation = {0.0, 0.0, 0.0, w};
    send(f.peer.odom, o, f.robot, "/odom");
  }
  for (int beams : {100, 200, 300}) send(f.peer.scan, scan(f.a, 2.0f, "base_link", beams), f.robot, "/scan");
  for (const char* frame : {"map", "world", "earth"}) send(f.peer.odom, odom(f.a, 9.0, 9.0, 0.0, frame), f.robot, "/odom");
  EXPECT_FALSE(f.robot.fault());
  expect_rejected(f.robot, log, {{"odom: pose.pose.orientation: not a unit quaternion", 4}, {"scan: ranges:", 3}, {"odom: header.frame_id", 3}});
}

TEST(BadInput, ATransformThatIsNotFiniteIsRefusedAndTheGoodOnesBesideItKept) {
  const LogCapture log;
  Fixture f(82);
  // odom -> base_link from tf: the pose is tf's from now on.
  send(f.peer.tf, tf_message(f.a, {transform(f.a, "odom", "base_link", 1.0)}), f.robot, "/tf");
  EXPECT_DOUBLE_EQ(f.robot.observe().odom_pose.x_m, 1.0);
  // One message: a good transform beside one that would make a loop and one with a NaN translation.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  send(f.peer.tf,
       tf_message(
           f.a, {transform(f.a, "odom", "base_link", 2.0), transform(f.a, "base_link", "odom", 1.0), transform(f.a, "odom", "base_footprint", nan)}),
       f.robot, "/tf");
  // And one whose translation is not finite on the robot's own edge, and one with a rotation not finite.
  send(f.peer.tf, tf_message(f.a, {transform(f.a, "odom", "base_link", std::numeric_limits<double>::infinity())}), f.robot, "/tf");
  send(f.peer.tf, tf_message(f.a, {transform(f.a, "odom", "base_link", 5.0, {nan, 0, 0, 1})}), f.robot, "/tf");
  const robot::Observation obs = f.robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 2.0);
  EXPECT_TRUE(std::isfinite(obs.odom_pose.y_m) && std::isfinite(obs.odom_pose.yaw_rad));
  EXPECT_FALSE(f.robot.fault());
  expect_rejected(f.robot, log,
                  {{"tf: transforms: a transform that makes a loop", 1},
                   {"tf: transforms.translation: a component is not finite", 2},
                   {"tf: transforms.rotation: a component is not finite", 1}});
}

TEST(BadInput, OdometryOfAChildFrameTfDoesNotConnectToTheBaseIsRefused) {
  const LogCapture log;
  Fixture f(83);
  for (int i = 0; i < 2; ++i) send(f.peer.odom, odom(f.a, 7.0, 7.0, 0.0, "odom", "elsewhere"), f.robot, "/odom");
  robot::Observation obs = f.robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 0.5);
  // Once tf connects the child to the base, its odometry is used.
  send(f.peer.tf, tf_message(f.a, {transform(f.a, "elsewhere", "base_link", 0.0)}), f.robot, "/tf");
  send(f.peer.odom, odom(f.a, 7.0, 7.0, 0.0, "odom", "elsewhere"), f.robot, "/odom");
  obs = f.robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 7.0);
  EXPECT_FALSE(f.robot.fault());
  expect_rejected(f.robot, log, {{"odom: child_frame_id", 2}});
}

TEST(BadInput, OdometryBeforeTheTfToItsChildIsNoFault) {
  // At the start tf may come after the first odometry (another process's tf_static is matched on its own):
  // that odometry is kept, and used once tf connects its child to the base, not counted as bad.
  test::use_loopback_dds();
  const LogCapture log;
  Arena a;
  RawPublisher peer(84);
  Ros2Robot robot(config(84), CameraRequest{true, kSide, kSide, 1});
  send(peer.odom, odom(a, 1.5, -0.5, 0.2, "odom", "base_footprint"), robot, "/odom");
  send(peer.scan, scan(a, 1.0f), robot, "/scan");
  send(peer.image, image(a, 10), robot, "/camera/image_raw");
  send(peer.tf, tf_message(a, {transform(a, "base_footprint", "base_link", 0.0)}), robot, "/tf");
  robot.wait_for_sensors();
  const robot::Observation obs = robot.observe();
  EXPECT_DOUBLE_EQ(obs.odom_pose.x_m, 1.5);
  EXPECT_DOUBLE_EQ(obs.odom_pose.y_m, -0.5);
  EXPECT_FALSE(robot.fault());
  expect_rejected(robot, log, {});
}

}  // namespace
}  // namespace vemx::ros2
