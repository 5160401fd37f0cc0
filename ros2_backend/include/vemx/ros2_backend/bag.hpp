#pragma once
// Camera frames out of a recorded bag: an MCAP of ROS 2 messages (ros2 bag's storage, or a vemx recording),
// its sensor_msgs/Image (rgb8, bgr8, mono8) or sensor_msgs/CompressedImage (jpeg, png) topic, converted as
// Ros2Robot converts a live camera's frames, so that vemx's memory scores a bag as it scores a robot.

#include <string>
#include <vector>

#include "vemx/robot/types.hpp"

namespace vemx::ros2 {

struct BagFrames {
  std::string topic;                 ///< the topic read
  std::string type;                  ///< its type: "sensor_msgs/msg/Image" or "sensor_msgs/msg/CompressedImage"
  std::vector<robot::Image> frames;  ///< in log-time order, each stamped with its log time (s)
  std::size_t skipped = 0;           ///< messages that were not a usable image (counted, not read)
  /// Why the file is incomplete (a recording cut short: what was read is up to its last complete chunk), or empty.
  std::string truncation;
};

/// Every frame of `topic` in the MCAP file at `path`, at `width` x `height` (0: as recorded) with `channels`
/// (1 grey, 3 RGB). An empty topic takes the bag's only camera topic. Throws vemx::InvalidArgument naming
/// the field: "mcap" for a file that is not an MCAP or is corrupt, or a bag without a camera topic;
/// "topic" for a topic the bag does not have, or whose schema or encoding is not a camera's.
BagFrames read_camera_frames(const std::string& path, const std::string& topic, int width, int height, int channels);

}  // namespace vemx::ros2
