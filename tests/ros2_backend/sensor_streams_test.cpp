// What a live Ros2Robot makes of two optional streams, and what it sends, from a raw peer on a loopback DDS
// domain of the test's own: /clock on simulated time (robot time is the clock's; a clock that jumps back
// stops the robot, with a zero cmd_vel on the wire), the camera as sensor_msgs/CompressedImage (PNG and JPEG
// decoded, converted to grey or RGB and sized as the camera's raw frames are; data that does not decode
// refused and counted), and cmd_vel clamped to the robot's limits.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <optional>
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

/// cmd_vel as the robot's base hears it.
class CommandListener {
 public:
  explicit CommandListener(dds::Participant& participant)
      : reader_(participant, geometry_msgs_msg_dds__Twist__desc, "rt/cmd_vel", dds::kDefaultQos) {}
  /// Waits up to 3 s for a command for which `wanted(linear, angular)` holds, calling `meanwhile()` every
  /// 10 ms (a controller commands again and again: what it writes before discovery matched both ends is not
  /// heard); true if one came. Every command heard on the way is kept: last() is the latest.
  template <typename F, typename G>
  bool wait_for(F&& wanted, G&& meanwhile) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    bool seen = false;
    for (int i = 0; !seen && std::chrono::steady_clock::now() < deadline; ++i) {
      if (i % 10 == 0) meanwhile();
      reader_.take([&](const msg::Twist& t) {
        last_ = t;
        seen = seen || wanted(t.linear.x, t.angular.z);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return seen;
  }
  std::optional<msg::Twist> last() const { return last_; }

 private:
  dds::Reader<msg::Twist> reader_;
  std::optional<msg::Twist> last_;
};

/// What every robot waits for before it is armed: a scan and odometry.
void send_scan_and_odometry(RawPublisher& peer, Arena& a, const Ros2Robot& robot) {
  send(peer.scan, scan(a, 1.0f), robot, "/scan");
  send(peer.odom, odom(a, 0.5, 0.25, 0.1), robot, "/odom");
}

/// The robot's settings for a test on `domain`, changed by `change`.
template <typename F>
Ros2Config config_with(int domain, F&& change) {
  Ros2Config c = config(domain);
  change(c);
  return c;
}

msg::Clock clock_at(double t_s) { return msg::Clock{dds::to_time(t_s)}; }

TEST(SimTime, RobotTimeIsTheClocksAndAClockThatJumpsBackStopsTheRobotWithItsOwnReason) {
  test::use_loopback_dds();
  Arena a;
  RawPublisher peer(85);
  CommandListener base(peer.participant);
  Ros2Robot robot(config_with(85, [](Ros2Config& c) { c.use_sim_time = true; }), CameraRequest{});
  send(peer.clock, clock_at(100.0), robot, "/clock");
  send_scan_and_odometry(peer, a, robot);
  robot.wait_for_sensors();
  // Robot time counts from the first clock heard.
  EXPECT_DOUBLE_EQ(robot.now_s(), 0.0);
  send(peer.clock, clock_at(102.5), robot, "/clock");
  EXPECT_DOUBLE_EQ(robot.now_s(), 2.5);
  ASSERT_TRUE(base.wait_for([](double v, double) { return v == 0.0625; },
                            [&] {
    robot.command({0.0625, 0.0});
  })) << "the robot's command never reached its base";

  // A bag looping: the clock goes back to 101 s.
  send(peer.clock, clock_at(101.0), robot, "/clock");
  ASSERT_TRUE(robot.fault());
  EXPECT_EQ(*robot.fault(), kClockJumpedBack);
  EXPECT_EQ(std::string(kClockJumpedBack), "clock_jumped_back");
  ASSERT_TRUE(base.wait_for([](double v, double w) { return v == 0.0 && w == 0.0; }, [] {})) << "no zero cmd_vel after the jump";
  // Robot time stands where it was, and whatever is commanded now goes out as zero.
  EXPECT_DOUBLE_EQ(robot.now_s(), 2.5);
  base.wait_for([](double v, double) { return v != 0.0; }, [&] { robot.command({0.2, 0.5}); });
  ASSERT_TRUE(base.last());
  EXPECT_EQ(base.last()->linear.x, 0.0);
  EXPECT_EQ(base.last()->angular.z, 0.0);
  const std::map<std::string, std::uint64_t> rejected = robot.describe().rejected;
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected.begin()->first.rfind("clock: jumped back", 0), 0u) << rejected.begin()->first;
  EXPECT_EQ(rejected.begin()->second, 1u);
}

TEST(SimTime, AClockThatStandsStillIsNoFault) {
  // A paused simulator sends the same time again: time does not go back, so nothing is wrong.
  test::use_loopback_dds();
  Arena a;
  RawPublisher peer(86);
  Ros2Robot robot(config_with(86, [](Ros2Config& c) { c.use_sim_time = true; }), CameraRequest{});
  send(peer.clock, clock_at(7.0), robot, "/clock");
  send_scan_and_odometry(peer, a, robot);
  robot.wait_for_sensors();
  for (int i = 0; i < 3; ++i) send(peer.clock, clock_at(7.5), robot, "/clock");
  EXPECT_DOUBLE_EQ(robot.now_s(), 0.5);
  EXPECT_FALSE(robot.fault());
  EXPECT_TRUE(robot.describe().rejected.empty());
}

TEST(Commands, AreClampedToTheRobotsLimitsAndWhatIsNotANumberIsZero) {
  test::use_loopback_dds();
  Arena a;
  RawPublisher peer(89);
  CommandListener base(peer.participant);
  Ros2Robot robot(config_with(
                      89,
                      [](Ros2Config& c) {
    c.max_linear_mps = 0.2;
    c.max_angular_radps = 1.5;
                      }),
                  CameraRequest{});
  send_scan_and_odometry(peer, a, robot);
  robot.wait_for_sensors();
  const auto heard = [&](robot::Twist asked, double linear, double angular) {
    return base.wait_for([&](double v, double w) { return v == linear && w == angular; }, [&] { robot.command(asked); });
  };
  EXPECT_TRUE(heard({5.0, -9.0}, 0.2, -1.5)) << "too fast is the limit";
  EXPECT_TRUE(heard({-0.3, 2.0}, -0.2, 1.5)) << "reversing too fast is the limit";
  EXPECT_TRUE(heard({0.15, -1.25}, 0.15, -1.25)) << "within the limits as asked";
  EXPECT_TRUE(heard({std::nan(""), 1.0}, 0.0, 1.0)) << "NaN linear is zero";
  EXPECT_TRUE(heard({0.1, std::numeric_limits<double>::infinity()}, 0.1, 0.0)) << "infinite angular is zero";
}

msg::CompressedImage compressed(Arena& a, const std::string& format, const std::vector<std::uint8_t>& bytes) {
  msg::CompressedImage m{};
  m.header = header(a, "camera_link");
  m.format = a.str(format);
  m.data = a.seq<dds_sequence_uint8>(bytes);
  return m;
}

std::vector<std::uint8_t> encoded(const cv::Mat& image, const char* extension) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(extension, image, bytes)) throw std::runtime_error(std::string("could not encode ") + extension);
  return bytes;
}

/// A BGR image `scale` times the camera's size of grey bars: camera column x has the value 4x + 3.
cv::Mat grey_bars(int scale) {
  cv::Mat m(kSide * scale, kSide * scale, CV_8UC3);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const auto v = std::uint8_t(4 * (x / scale) + 3);
      m.at<cv::Vec3b>(y, x) = {v, v, v};
    }
  return m;
}

void expect_bars(const robot::Observation& obs) {
  ASSERT_EQ(obs.image.width, kSide);
  ASSERT_EQ(obs.image.height, kSide);
  ASSERT_EQ(obs.image.channels, 1);
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x) ASSERT_EQ(int(obs.image.pixels[std::size_t(y * kSide + x)]), 4 * x + 3) << "at " << x << "," << y;
}

TEST(CompressedImage, PngAndJpegAreTheCamerasFramesAndDataThatDoesNotDecodeIsRefused) {
  test::use_loopback_dds();
  Arena a;
  RawPublisher peer(87);
  Ros2Robot robot(config_with(87, [](Ros2Config& c) { c.compressed_image = true; }), CameraRequest{true, kSide, kSide, 1});
  const std::string topic = "/camera/image_raw/compressed";
  send_scan_and_odometry(peer, a, robot);
  // PNG is lossless: grey bars in BGR come out as those greys, exactly.
  send(peer.compressed_image, compressed(a, "png", encoded(grey_bars(1), ".png")), robot, topic);
  robot.wait_for_sensors();
  expect_bars(robot.observe());
  // Twice the camera's size: averaged down to it, 2 x 2 pixels of one value each.
  send(peer.compressed_image, compressed(a, "png", encoded(grey_bars(2), ".png")), robot, topic);
  expect_bars(robot.observe());
  // JPEG of one flat grey: within the codec's rounding of it.
  send(peer.compressed_image, compressed(a, "jpeg", encoded(cv::Mat(kSide, kSide, CV_8UC3, cv::Scalar(90, 90, 90)), ".jpg")), robot, topic);
  robot::Observation obs = robot.observe();
  ASSERT_EQ(obs.image.pixels.size(), std::size_t(kSide * kSide));
  for (std::uint8_t p : obs.image.pixels) ASSERT_NEAR(int(p), 90, 2);
  // Data that is no image, and none at all: refused, counted, no new frame.
  const std::string text = "not an image";
  send(peer.compressed_image, compressed(a, "png", std::vector<std::uint8_t>(text.begin(), text.end())), robot, topic);
  send(peer.compressed_image, compressed(a, "jpeg", {}), robot, topic);
  EXPECT_TRUE(robot.observe().image.pixels.empty());
  // A good frame after them is used.
  send(peer.compressed_image, compressed(a, "png", encoded(grey_bars(1), ".png")), robot, topic);
  expect_bars(robot.observe());
  EXPECT_FALSE(robot.fault());
  const std::map<std::string, std::uint64_t> rejected = robot.describe().rejected;
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected.begin()->first, "compressed_image: data does not decode");
  EXPECT_EQ(rejected.begin()->second, 2u);
}

TEST(CompressedImage, AColourFrameComesInTheCamerasRgbOrder) {
  // image_transport encodes BGR frames; vemx's camera frames are RGB.
  test::use_loopback_dds();
  Arena a;
  RawPublisher peer(88);
  Ros2Robot robot(config_with(88, [](Ros2Config& c) { c.compressed_image = true; }), CameraRequest{true, kSide, kSide, 3});
  send_scan_and_odometry(peer, a, robot);
  send(peer.compressed_image, compressed(a, "png", encoded(cv::Mat(kSide, kSide, CV_8UC3, cv::Scalar(10, 20, 30)), ".png")), robot,
       "/camera/image_raw/compressed");
  robot.wait_for_sensors();
  const robot::Observation obs = robot.observe();
  ASSERT_EQ(obs.image.channels, 3);
  ASSERT_EQ(obs.image.pixels.size(), std::size_t(kSide * kSide * 3));
  for (std::size_t i = 0; i < obs.image.pixels.size(); i += 3) {
    ASSERT_EQ(int(obs.image.pixels[i]), 30);  // red
    ASSERT_EQ(int(obs.image.pixels[i + 1]), 20);
    ASSERT_EQ(int(obs.image.pixels[i + 2]), 10);
  }
}

}  // namespace
}  // namespace vemx::ros2
