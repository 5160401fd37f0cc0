#pragma once
// Tunables of the simulated robot. Defaults are the TurtleBot3 Burger's and the paper's values.

#include <cstdint>
#include <optional>

#include "vemx/robot/robot.hpp"

namespace vemx::sim {

struct CameraConfig {
  bool enabled = true;
  int width = 64;  ///< the paper's model input; up to 256 (or more) configurable
  int height = 64;
  int channels = 1;              ///< 1 = grey (the paper), 3 = RGB
  double hfov_rad = 1.0856;      ///< TurtleBot3 (Raspberry Pi) camera horizontal field of view
  double mount_forward_m = 0.1;  ///< at the front of the 0.105 m radius base
  double mount_height_m = 0.1;
  /// Tilt below the horizon (the paper code's robot, turtlebot3_burger_for_autorace: 0.174 rad down).
  double pitch_rad = 0.0;
  /// The sensor's width over its height, squashed into width x height as the paper's code resized 320x240
  /// frames to 256x256 (4:3 = 1.3333); 0: the frame's own shape (square pixels).
  double sensor_aspect = 0.0;
  double near_m = 0.05;
  double far_m = 40.0;
};

struct LaserConfig {
  int beams = 360;  ///< one per degree, counter-clockwise from straight ahead (LDS-01)
  double range_min_m = 0.12;
  double range_max_m = 3.5;
  double mount_height_m = 0.17;  ///< LDS-01 on the Burger's top plate
  double noise_stddev_m = 0.0;   ///< optional seeded Gaussian noise on each return
};

struct OdometryConfig {
  /// Odometry is ground truth unless these are set: each step's travelled distance and turn are scaled by
  /// (1 + N(0, stddev^2)), so the estimate drifts like wheel odometry.
  double linear_drift_stddev = 0.0;
  double angular_drift_stddev = 0.0;
};

struct DriveConfig {
  robot::MotionLimits limits;             ///< top speed 0.11 m/s (the paper halved the Burger's speed)
  double hardware_max_linear_mps = 0.22;  ///< TurtleBot3 Burger; the top speed may not exceed it
  double hardware_max_angular_radps = 2.84;
  double robot_height_m = 0.192;
  double physics_rate_hz = 50.0;  ///< kinematics and collision substeps per second of robot time
};

struct SimConfig {
  std::uint64_t seed = 0;                  ///< start pose, sensor noise and noisy-TV frames all derive from it
  std::optional<robot::Pose2> start_pose;  ///< drawn from the world's spawn region when absent
  CameraConfig camera;
  LaserConfig laser;
  OdometryConfig odometry;
  DriveConfig drive;
};

}  // namespace vemx::sim
