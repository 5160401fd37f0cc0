#pragma once
// A trial as ROS 2 messages in an MCAP file (profile ros2, schemas ros2msg, messages CDR), the topics and
// types a ROS 2 robot and vemx's view publish, so that Foxglove Studio, ros2 bag and vemx-memory eval read
// it as they read a bag recorded on a robot. Log and header times are the robot's clock. The bytes are
// Cyclone DDS's own CDR of the same idlc types vemx puts on the wire.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vemx/mcap/mcap.hpp"
#include "vemx/robot/types.hpp"
#include "vemx/ros2_backend/view.hpp"

namespace vemx::ros2 {

/// A topic of a recording: its absolute ROS 2 name and its type.
struct RecordedTopic {
  const char* topic;
  const char* type;  ///< "sensor_msgs/msg/LaserScan"
};
/// Every topic a recording has, in the order their channels are made.
const std::vector<RecordedTopic>& recorded_topics();

/// Where the robot's frames are (REP 105, TurtleBot3 Burger's names) and its sensors on it.
struct RecordingFrames {
  std::string odom = "odom";
  std::string footprint = "base_footprint";
  std::string base = "base_link";
  std::string scan = "base_scan";
  std::string camera = "camera_link";
  double scan_height_m = 0.17;    ///< the LDS-01 on the top plate, over the base's centre
  double camera_forward_m = 0.1;  ///< the camera ahead of the base's centre
  double camera_height_m = 0.1;
};

class McapRecorder final : public ViewPublisher {
 public:
  /// Adds every topic's schema and channel to `writer`, which must outlive the recorder.
  explicit McapRecorder(mcap::Writer& writer, RecordingFrames frames = {});
  ~McapRecorder() override;
  McapRecorder(const McapRecorder&) = delete;
  McapRecorder& operator=(const McapRecorder&) = delete;

  /// The robot's clock (s, >= 0) for what is recorded next: its log time and header stamps.
  void set_time(double stamp_s);
  /// /tf_static: footprint -> base -> scan and camera.
  void record_static_transforms();
  /// /scan (in the scan frame; the scan's own stamp in its header).
  void record_scan(const robot::LaserScan& scan);
  /// /odom and /tf (odom -> footprint).
  void record_odometry(const robot::Pose2& pose, const robot::Twist& twist);
  /// /camera/image_raw: mono8 for a grey frame, rgb8 for a colour one, as the memory saw it.
  void record_image(const robot::Image& image);
  /// /vemx/rooms: a room event as one line of JSON (std_msgs/String).
  void record_room_event(const std::string& json);
  /// The messages recorded so far, by topic (every topic of recorded_topics(), 0 where none).
  std::map<std::string, std::uint64_t> message_counts() const;

  // vemx's view: /map, /vemx/path, /vemx/frontiers, /vemx/goal, /vemx/ssim.
  void publish_map(const GridView& grid) override;
  void publish_path(const std::vector<robot::Pose2>& path) override;
  void publish_frontiers(const std::vector<FrontierView>& frontiers) override;
  void publish_goal(const robot::Pose2& goal) override;
  void publish_ssim(double ssim) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::ros2
