// A ROS 2 subscriber for the tests, as any node on the robot's domain would be: prints each cmd_vel it
// hears ("WALL_S LINEAR ANGULAR", flushed) until SIGTERM or SIGINT; TwistStamped ones with their frame
// ("WALL_S LINEAR ANGULAR FRAME"). Usage: cmd_vel_probe DOMAIN [stamped] [NAMESPACE]

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "dds.hpp"
#include "messages.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  using namespace vemx::ros2;
  if (argc < 2) {
    std::fprintf(stderr, "usage: cmd_vel_probe DOMAIN [stamped] [NAMESPACE]\n");
    return 2;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  const bool stamped = argc > 2 && std::strcmp(argv[2], "stamped") == 0;
  const std::string ros_namespace = argc > 3 ? argv[3] : "";
  dds::Participant participant(std::atoi(argv[1]));
  const std::string topic = dds::topic_name(ros_namespace, "cmd_vel");
  const auto start = std::chrono::steady_clock::now();
  auto print = [&](const msg::Twist& t, const char* frame) {
    std::printf("%.3f %.6f %.6f%s%s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), t.linear.x, t.angular.z,
                frame ? " " : "", frame ? frame : "");
    std::fflush(stdout);
  };
  if (stamped) {
    dds::Reader<msg::TwistStamped> reader(participant, geometry_msgs_msg_dds__TwistStamped__desc, topic, dds::kDefaultQos);
    while (!g_stop) {
      reader.take([&](const msg::TwistStamped& m) { print(m.twist, m.header.frame_id ? m.header.frame_id : ""); });
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  } else {
    dds::Reader<msg::Twist> reader(participant, geometry_msgs_msg_dds__Twist__desc, topic, dds::kDefaultQos);
    while (!g_stop) {
      reader.take([&](const msg::Twist& m) { print(m, nullptr); });
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  return 0;
}
