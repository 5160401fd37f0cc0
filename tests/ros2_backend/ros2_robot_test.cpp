// The ROS 2 robot against the emulator, both in this process on a loopback DDS domain of their own: the
// robot hears the emulated TurtleBot3 and drives it; its faults stop it.

#include "vemx/ros2_backend/ros2_robot.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <future>
#include <thread>

#include "../support/dds_loopback.hpp"
#include "vemx/ros2_backend/emulator.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

namespace vemx::ros2 {
namespace {

/// The simulated TurtleBot3 published by the emulator on a thread of its own (which owns the simulator:
/// its camera's EGL context is current on that thread only).
struct EmulatedRobot {
  EmulatedRobot(int domain, double rate, bool stamped = false) {
    std::promise<robot::Pose2> started;
    std::future<robot::Pose2> start_pose = started.get_future();
    thread = std::thread([this, domain, rate, stamped, &started] {
      sim::SimConfig sc;
      sc.seed = 1;
      sim::SimRobot sim(sim::load_world("eight_rooms"), sc);
      EmulatorConfig c;
      c.domain_id = domain;
      c.rate = rate;
      c.cmd_vel_stamped = stamped;
      RobotEmulator emulator(sim, c);
      started.set_value(sim.true_pose());
      stats = emulator.run(stop);
    });
    start = start_pose.get();
  }
  ~EmulatedRobot() { kill(); }
  void kill() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  robot::Pose2 start;
  std::atomic<bool> stop{false};
  EmulatorStats stats;
  std::thread thread;
};

Ros2Config robot_config(int domain, bool sim_time) {
  Ros2Config c;
  c.domain_id = domain;
  c.use_sim_time = sim_time;
  c.connect_timeout_s = 10.0;
  return c;
}

TEST(Ros2Robot, HearsTheEmulatedTurtleBotAndDrivesIt) {
  test::use_loopback_dds();
  EmulatedRobot emulated(41, 4.0);
  Ros2Robot robot(robot_config(41, true), CameraRequest{true, 64, 64, 1});
  robot.wait_for_sensors();
  const robot::Pose2 start = emulated.start;
  robot::Observation obs = robot.observe();
  EXPECT_NEAR(obs.odom_pose.x_m, start.x_m, 1e-6);
  EXPECT_NEAR(obs.odom_pose.y_m, start.y_m, 1e-6);
  EXPECT_NEAR(obs.odom_pose.yaw_rad, start.yaw_rad, 1e-6);
  ASSERT_EQ(obs.scan.ranges_m.size(), 360u);
  EXPECT_EQ(obs.image.width, 64);
  EXPECT_EQ(obs.image.channels, 1);
  // Turning in place for 2 s of robot time at 0.5 rad/s turns it by about 1 rad.
  const double t0 = robot.now_s();
  while (robot.now_s() - t0 < 2.0) {
    robot.command({0.0, 0.5});
    robot.advance(0.1);
  }
  robot.command({});
  robot.advance(0.3);
  obs = robot.observe();
  const double turned = std::abs(robot::normalize_angle(obs.odom_pose.yaw_rad - start.yaw_rad));
  EXPECT_GT(turned, 0.7);
  EXPECT_LT(turned, 1.3);
  EXPECT_FALSE(robot.fault());
  const robot::RobotDescription d = robot.describe();
  EXPECT_EQ(d.kind, "ros2");
  bool saw_scan = false;
  for (const auto& t : d.topics)
    if (t.name == "/scan") {
      saw_scan = true;
      EXPECT_NEAR(t.rate_hz, 5.0, 0.5);  // robot time: 5 Hz whatever the rate
    }
  EXPECT_TRUE(saw_scan);
  EXPECT_TRUE(d.rejected.empty());
}

TEST(Ros2Robot, TheEmulatorGoneIsASensorTimeoutWithinTheLimit) {
  test::use_loopback_dds();
  EmulatedRobot emulated(42, 4.0);
  Ros2Robot robot(robot_config(42, true), CameraRequest{});
  robot.wait_for_sensors();
  robot.command({0.1, 0.0});
  emulated.kill();
  const auto killed = std::chrono::steady_clock::now();
  while (!robot.fault() && std::chrono::steady_clock::now() - killed < std::chrono::seconds(3)) robot.advance(0.1);
  const double after_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  ASSERT_TRUE(robot.fault());
  EXPECT_EQ(*robot.fault(), kSensorTimeout);
  EXPECT_LT(after_s, 1.5);
}

TEST(Ros2Robot, NoRobotOnTheDomainIsRefusedNamingTheSilentTopics) {
  test::use_loopback_dds();
  Ros2Config c = robot_config(43, false);
  c.connect_timeout_s = 0.3;
  Ros2Robot robot(c, CameraRequest{true});
  try {
    robot.wait_for_sensors();
    FAIL() << "expected a refusal";
  } catch (const FailedPrecondition& e) {
    EXPECT_NE(std::string(e.what()).find("/scan"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/camera/image_raw"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vemx::ros2
