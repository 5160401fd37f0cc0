#pragma once
// A ROS 2 robot (a TurtleBot3 with rmw_cyclonedds_cpp, or anything that speaks the same topics) driven over
// Cyclone DDS, with no ROS installation: scan, odom, tf, tf_static, the camera, vemx/explore/resume, (on
// simulated time) clock and (map_source topic) the SLAM map in; cmd_vel, or with drive nav2 goals to Nav2's
// NavigateToPose instead (navigator()), and vemx's view out. Its clock is the robot's: the wall clock, or
// /clock with use_sim_time.
//
// Safety, as a real robot needs: commands are clamped to the limits; a zero velocity goes out (with nav2:
// the running goal is cancelled) when the robot faults and when this object is destroyed; no scan or
// odometry for sensor_timeout_s, or a clock that jumps backwards, is a fault that stops it. Messages it cannot use are counted by reason, logged and
// dropped (describe()). A receive thread takes the samples; the trial's thread reads the latest state.

#include <memory>
#include <optional>
#include <string>

#include "vemx/robot/robot.hpp"
#include "vemx/ros2_backend/config.hpp"
#include "vemx/ros2_backend/view.hpp"

namespace vemx::ros2 {

/// The frames a trial's memory wants: grey or RGB at the model's size (converted and resized with
/// OpenCV); none for a blind (frontier) trial.
struct CameraRequest {
  bool enabled = false;
  int width = 64;
  int height = 64;
  int channels = 1;
};

/// The faults a ROS 2 robot reports through fault(), which trials end with.
inline constexpr const char* kSensorTimeout = "sensor_timeout";
inline constexpr const char* kClockJumpedBack = "clock_jumped_back";

class Ros2Robot final : public robot::Robot {
 public:
  /// Joins the DDS domain, subscribes and advertises; throws vemx::InvalidArgument for a bad config.
  explicit Ros2Robot(Ros2Config config, CameraRequest camera = {});
  /// Sends a zero velocity (and waits up to 0.5 s for the robot to acknowledge it), then leaves the domain.
  ~Ros2Robot() override;

  /// Waits until a scan, a pose and (with a camera) a frame have arrived; throws vemx::FailedPrecondition
  /// naming the topics still silent after connect_timeout_s. Arms the sensor watchdog.
  void wait_for_sensors();

  robot::Observation observe() override;
  void command(const robot::Twist& twist) override;
  /// Waits until a scan newer than the last observed arrives (so that the controller answers a scan at once)
  /// or, when the laser is slower than the ticks, until `period_s` of robot time has passed since the last
  /// tick; returns early on a fault.
  void advance(double period_s) override;
  double now_s() const override;
  robot::ClockMode clock_mode() const override { return robot::ClockMode::wall; }
  robot::MotionLimits limits() const override;
  std::optional<std::string> fault() const override;
  robot::RobotDescription describe() const override;
  /// With drive nav2, the robot's Nav2 (NavigateToPose); null with drive cmd_vel.
  robot::Navigator* navigator() override;
  /// vemx/explore/resume's last word was false.
  bool paused() const override;

  ViewPublisher& view();
  const Ros2Config& config() const;
  int domain() const;

 private:
  struct Impl;
  class Nav2Navigator;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<Nav2Navigator> navigator_;
};

/// Checks every field (Ros2Config::fields()); throws vemx::InvalidArgument naming it.
void validate(const Ros2Config& config);

}  // namespace vemx::ros2
