#pragma once
// The kinds of robot vemx drives, the one list of them: the names a request's `robot` field, a server
// config's `robots` list, the CLIs' --robot and a host's kind use. Each kind has one host
// (sim_host::SimHost, ros2_host::Ros2Host); the server makes the hosts its config names.

#include <array>
#include <string>
#include <string_view>

namespace vemx {

inline constexpr std::string_view kSimRobot = "sim";    ///< the simulated robot
inline constexpr std::string_view kRos2Robot = "ros2";  ///< a real robot over ROS 2 DDS

struct RobotKindSpec {
  std::string_view name;
  std::string_view description;
};

/// In the protocol's order (PROTOCOL.md §5.2: StartTrial.robot).
inline constexpr std::array<RobotKindSpec, 2> kRobotKinds{{
    {kSimRobot, "the simulator"},
    {kRos2Robot, "a real robot over ROS 2 DDS"},
}};

inline bool is_robot_kind(std::string_view name) {
  for (const RobotKindSpec& k : kRobotKinds)
    if (k.name == name) return true;
  return false;
}

/// The names joined: "sim, ros2", or with `last` before the final one ("sim or ros2").
inline std::string robot_kind_names(std::string_view separator = ", ", std::string_view last = ", ") {
  std::string out;
  for (std::size_t i = 0; i < kRobotKinds.size(); ++i) {
    if (i > 0) out += i + 1 == kRobotKinds.size() ? last : separator;
    out += kRobotKinds[i].name;
  }
  return out;
}

}  // namespace vemx
