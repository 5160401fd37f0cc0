#pragma once
// Trials on a real robot over ROS 2 (explorer::RobotHost). A trial names the robot by its DDS domain and
// namespace; its `world` is a label for the building. One trial at a time per robot (exclusive_robot()).
// The robot's settings (ros2::Ros2Config: topics, frames, QoS choices, timeouts, limits) come from the
// server's config, each overridable per trial as the option "robot.NAME".

#include <optional>
#include <string>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/ros2_backend/config.hpp"

namespace vemx::ros2_host {

class Ros2Host final : public explorer::RobotHost {
 public:
  /// `defaults`: every trial's robot settings before its own options; throws vemx::InvalidArgument for a bad one.
  explicit Ros2Host(ros2::Ros2Config defaults = {});
  const explorer::HostInfo& info() const override { return info_; }
  /// Any label of letters, digits, '_', '-' and '.', up to 64 characters.
  void check_world(const std::string& world) const override;
  void check_target(const explorer::RobotTarget& target) const override;
  /// "ros2 domain D namespace /NS", the domain resolved as the robot's participant will resolve it.
  std::string exclusive_robot(const explorer::TrialConfig& config) const override;
  /// Joins the robot's domain and waits for its sensors (vemx::FailedPrecondition naming the silent topics).
  explorer::HostedTrial open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) override;

  /// The robot settings a trial with `target` gets: the defaults, its domain and namespace, its options.
  ros2::Ros2Config effective_config(const explorer::RobotTarget& target) const;
  const ros2::Ros2Config& defaults() const { return defaults_; }

 private:
  ros2::Ros2Config defaults_;
  explorer::HostInfo info_;
};

}  // namespace vemx::ros2_host
