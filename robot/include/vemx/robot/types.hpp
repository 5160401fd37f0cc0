#pragma once
// Value types exchanged with a robot, in SI units and ROS conventions (REP 103: x forward, z up,
// yaw counter-clockwise). They mirror the ROS messages a real robot publishes so that a DDS
// backend can fill them field by field.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

namespace vemx::robot {

/// A point in the plane, metres.
struct Point2 {
  double x = 0.0;
  double y = 0.0;
};

/// Whether `p` lies inside the polygon (an open ring of vertices), by the crossing number; a point exactly
/// on an edge may fall either side.
bool point_in_polygon(Point2 p, const std::vector<Point2>& polygon);

/// A planar pose in the world (or odometry) frame.
struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;  ///< counter-clockwise from +x, normalised to (-pi, pi]
};

/// Body-frame velocity command or measurement of a differential-drive robot.
struct Twist {
  double linear_mps = 0.0;     ///< forward speed
  double angular_radps = 0.0;  ///< counter-clockwise turn rate
};

/// A planar laser scan, as sensor_msgs/LaserScan. A beam without a return holds +inf, as in ROS.
struct LaserScan {
  double stamp_s = 0.0;
  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  double range_min_m = 0.12;  ///< TurtleBot3 LDS-01
  double range_max_m = 3.5;   ///< TurtleBot3 LDS-01
  std::vector<float> ranges_m;

  static constexpr float no_return = std::numeric_limits<float>::infinity();
  /// Bearing of beam `i` in the robot frame.
  double angle_of(std::size_t i) const { return angle_min_rad + angle_increment_rad * double(i); }
};

/// A camera frame: row-major, top row first, channels interleaved (1 = grey, 3 = RGB), 8 bits each.
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  double stamp_s = 0.0;
  std::vector<std::uint8_t> pixels;

  std::size_t size_bytes() const { return std::size_t(width) * std::size_t(height) * std::size_t(channels); }
  std::uint8_t at(int row, int col, int channel = 0) const {
    return pixels[(std::size_t(row) * std::size_t(width) + std::size_t(col)) * std::size_t(channels) + std::size_t(channel)];
  }
};

/// An occupancy grid from the robot's own mapper (a SLAM node's map), in the frame of the robot's pose:
/// cells row by row from the origin's corner (the lower left, the grid not rotated), -1 unknown, 0 free,
/// 100 occupied (the robot has thresholded its mapper's 0-100 values).
struct MapGrid {
  double stamp_s = 0.0;
  double resolution_m = 0.05;
  Point2 origin;
  int width = 0, height = 0;
  std::vector<std::int8_t> cells;
};

/// Everything the robot sensed at one instant.
struct Observation {
  double stamp_s = 0.0;
  Pose2 odom_pose;  ///< odometry estimate (ground truth in simulation unless drift is enabled)
  Twist twist;      ///< measured body velocity
  LaserScan scan;
  /// Where the robot was when `scan` was taken, where that differs from odom_pose: a real robot's scan
  /// (5 Hz) lags its odometry (30 Hz), and a map built at the newer pose smears when the robot turns.
  std::optional<Pose2> scan_pose;
  Image image;
  std::uint32_t bumps = 0;  ///< collisions since start (bumper events)
  /// The robot's own map, for a robot whose mapper the explorer maps with (ROS 2: robot.map_source topic);
  /// null otherwise, and the explorer maps the scans itself.
  std::shared_ptr<const MapGrid> map;
};

/// Normalises an angle to (-pi, pi].
double normalize_angle(double angle_rad);

}  // namespace vemx::robot
