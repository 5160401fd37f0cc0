#pragma once
// The ROS 2 messages vemx speaks (idlc-generated C structs, named here as ROS names them) and their
// conversions to and from vemx's robot types. Each check_* returns why a message cannot be used, naming the
// field (Rejection: the reason it is counted by, the values for the log), or nothing when it is sound: a real
// robot's bad message is counted and dropped, never trusted.

#include <Eigen/Geometry>
#include <optional>
#include <string>

#include "action_msgs.h"
#include "builtin_interfaces.h"
#include "geometry_msgs.h"
#include "nav2_msgs.h"
#include "nav_msgs.h"
#include "rejection.hpp"
#include "rmw_request_header.h"
#include "rosgraph_msgs.h"
#include "sensor_msgs.h"
#include "std_msgs.h"
#include "tf2_msgs.h"
#include "unique_identifier_msgs.h"
#include "vemx/robot/types.hpp"
#include "visualization_msgs.h"

namespace vemx::ros2::msg {

using Time = builtin_interfaces_msg_dds__Time_;
using Duration = builtin_interfaces_msg_dds__Duration_;
using Header = std_msgs_msg_dds__Header_;
using Float32 = std_msgs_msg_dds__Float32_;
using String = std_msgs_msg_dds__String_;
using Bool = std_msgs_msg_dds__Bool_;
using Empty = std_msgs_msg_dds__Empty_;
using ColorRGBA = std_msgs_msg_dds__ColorRGBA_;
using Vector3 = geometry_msgs_msg_dds__Vector3_;
using Point = geometry_msgs_msg_dds__Point_;
using Quaternion = geometry_msgs_msg_dds__Quaternion_;
using Pose = geometry_msgs_msg_dds__Pose_;
using PoseStamped = geometry_msgs_msg_dds__PoseStamped_;
using PoseWithCovariance = geometry_msgs_msg_dds__PoseWithCovariance_;
using Twist = geometry_msgs_msg_dds__Twist_;
using TwistStamped = geometry_msgs_msg_dds__TwistStamped_;
using TwistWithCovariance = geometry_msgs_msg_dds__TwistWithCovariance_;
using Transform = geometry_msgs_msg_dds__Transform_;
using TransformStamped = geometry_msgs_msg_dds__TransformStamped_;
using LaserScan = sensor_msgs_msg_dds__LaserScan_;
using Image = sensor_msgs_msg_dds__Image_;
using CompressedImage = sensor_msgs_msg_dds__CompressedImage_;
using Odometry = nav_msgs_msg_dds__Odometry_;
using MapMetaData = nav_msgs_msg_dds__MapMetaData_;
using OccupancyGrid = nav_msgs_msg_dds__OccupancyGrid_;
using Path = nav_msgs_msg_dds__Path_;
using TFMessage = tf2_msgs_msg_dds__TFMessage_;
using Clock = rosgraph_msgs_msg_dds__Clock_;
using UVCoordinate = visualization_msgs_msg_dds__UVCoordinate_;
using MeshFile = visualization_msgs_msg_dds__MeshFile_;
using Marker = visualization_msgs_msg_dds__Marker_;
using MarkerArray = visualization_msgs_msg_dds__MarkerArray_;
// An action's types (action_msgs, and nav2_msgs/action/NavigateToPose as rosidl makes them), each request
// and reply after rmw_cyclonedds_cpp's header.
using RequestHeader = rmw_cyclonedds_RequestHeader_;
using UUID = unique_identifier_msgs_msg_dds__UUID_;
using GoalInfo = action_msgs_msg_dds__GoalInfo_;
using GoalStatus = action_msgs_msg_dds__GoalStatus_;
using GoalStatusArray = action_msgs_msg_dds__GoalStatusArray_;
using CancelGoalRequest = action_msgs_srv_dds__CancelGoal_Request_;
using CancelGoalResponse = action_msgs_srv_dds__CancelGoal_Response_;
using NavigateToPoseGoal = nav2_msgs_action_dds__NavigateToPose_Goal_;
using NavigateToPoseResult = nav2_msgs_action_dds__NavigateToPose_Result_;
using NavigateToPoseFeedback = nav2_msgs_action_dds__NavigateToPose_Feedback_;
using NavigateToPoseSendGoalRequest = nav2_msgs_action_dds__NavigateToPose_SendGoal_Request_;
using NavigateToPoseSendGoalResponse = nav2_msgs_action_dds__NavigateToPose_SendGoal_Response_;
using NavigateToPoseGetResultRequest = nav2_msgs_action_dds__NavigateToPose_GetResult_Request_;
using NavigateToPoseGetResultResponse = nav2_msgs_action_dds__NavigateToPose_GetResult_Response_;
using NavigateToPoseFeedbackMessage = nav2_msgs_action_dds__NavigateToPose_FeedbackMessage_;

}  // namespace vemx::ros2::msg

namespace vemx::ros2 {

/// A string field of a received sample (never null in Cyclone's samples; "" if it were).
inline std::string text_of(const char* s) { return s ? std::string(s) : std::string(); }

/// A planar pose from a 3D transform: its x, y and the yaw of its rotation about z.
robot::Pose2 to_pose2(const Eigen::Isometry3d& t);
Eigen::Isometry3d to_isometry(const msg::Transform& t);
Eigen::Isometry3d to_isometry(const msg::Pose& p);
msg::Pose to_pose_msg(const robot::Pose2& p);
msg::Quaternion yaw_quaternion(double yaw_rad);

/// Why a quaternion cannot be a rotation (a component not finite, a norm off 1 by more than 1e-3), or nothing.
std::optional<Rejection> check_quaternion(const msg::Quaternion& q, const std::string& field);
/// Why a vector cannot be a translation (a component not finite), or nothing.
std::optional<Rejection> check_finite(const msg::Vector3& v, const std::string& field);

/// A LaserScan is sound when its angles are finite with a non-zero increment, its range count equals
/// round((angle_max - angle_min) / angle_increment) + 1 (ROS's convention: both ends included) and its
/// intensities are empty or as many as the ranges. NaN and inf ranges are fine: they are "no return".
std::optional<Rejection> check_scan(const msg::LaserScan& scan);
/// The scan in the robot frame: its bearings turned by `yaw_offset_rad` (the laser's mounting yaw on the
/// base); NaN, and returns outside [range_min, range_max], become no_return.
robot::LaserScan to_scan(const msg::LaserScan& scan, double yaw_offset_rad, double stamp_s);

/// An OccupancyGrid is sound when its resolution is positive and finite, its origin finite and not rotated
/// about z (vemx's grids are axis-aligned), and data holds width * height cells.
std::optional<Rejection> check_map(const msg::OccupancyGrid& map);
/// The grid with its cells thresholded: -1 (and any value outside [0, 100]) unknown, up to `free_max` free
/// (0), from `occupied_min` occupied (100), unknown between.
robot::MapGrid to_map(const msg::OccupancyGrid& map, int free_max, int occupied_min, double stamp_s);

/// An Image is sound when its encoding is rgb8, bgr8 or mono8, it is little-endian or one byte per channel,
/// step >= width * channels and data holds exactly step * height bytes.
std::optional<Rejection> check_image(const msg::Image& image);
/// The frame at `width` x `height` with `channels` (1 grey, 3 RGB), converted and resized with OpenCV
/// (area interpolation); the received size where width or height is 0.
robot::Image to_image(const msg::Image& image, int width, int height, int channels, double stamp_s);
/// A CompressedImage (jpeg or png) decoded, converted and resized as to_image; nothing when it does not decode.
std::optional<robot::Image> to_image(const msg::CompressedImage& image, int width, int height, int channels, double stamp_s);

}  // namespace vemx::ros2
