#pragma once
// Why a received message cannot be used, in two parts. The reason names the field and what is wrong with
// it, in the same words for every message wrong the same way: messages are counted by it (a robot's
// describe().rejected, a trial's report), so that a driver whose every message is off by another amount
// makes one count that grows, not one reason per message. The detail holds the values received that make it
// so (a norm, a count, a frame id), for the log.

#include <string>

namespace vemx::ros2 {

struct Rejection {
  std::string reason;  ///< "ranges: the count disagrees with angle_min, angle_max and angle_increment"
  std::string detail;  ///< "359 ranges where they give 360"
};

}  // namespace vemx::ros2
