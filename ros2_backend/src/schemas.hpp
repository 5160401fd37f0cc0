#pragma once
// The ROS 2 message definitions of what vemx records, as an MCAP schema of encoding "ros2msg" holds them
// (and ros2 bag writes them): the type's .msg fields first, then each type it uses (breadth first, once), after a line of
// 80 '=' and "MSG: package/Type". Written from the ROS 2 definitions (common_interfaces, rcl_interfaces),
// field for field as the IDL in ros2_backend/idl declares them, so a reader decoding by the schema reads
// the bytes Cyclone wrote.

#include <string>

namespace vemx::ros2 {

/// The ros2msg schema of `type` ("sensor_msgs/msg/LaserScan"); throws std::invalid_argument for a type vemx
/// does not record.
std::string ros2msg_schema(const std::string& type);

}  // namespace vemx::ros2
