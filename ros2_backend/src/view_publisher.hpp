#pragma once
// ViewPublisher over DDS: map (reliable, transient local, like map_server), path, frontier markers, goal and
// SSIM (rclcpp's default QoS), stamped and framed by the robot that owns it.

#include <functional>
#include <string>

#include "dds.hpp"
#include "messages.hpp"
#include "vemx/ros2_backend/config.hpp"
#include "vemx/ros2_backend/view.hpp"

namespace vemx::ros2 {

/// The map as nav_msgs/OccupancyGrid (its data a view of `grid.cells`: the message must not outlive it).
msg::OccupancyGrid grid_message(const GridView& grid, const msg::Header& header);
/// A sphere per frontier (red: a curiosity bonus, the strongest most saturated; grey: none), and a DELETE for
/// each of the `previous` markers beyond them, so that the array replaces the last one. Its strings are static.
std::vector<msg::Marker> frontier_markers(const std::vector<FrontierView>& frontiers, std::size_t previous, const msg::Header& header);

class DdsViewPublisher final : public ViewPublisher {
 public:
  /// `frame` names the frame poses are in now; `stamp` is the robot's ROS time now.
  DdsViewPublisher(dds::Participant& participant, const Ros2Config& config, std::function<std::string()> frame, std::function<msg::Time()> stamp);
  void publish_map(const GridView& grid) override;
  void publish_path(const std::vector<robot::Pose2>& path) override;
  void publish_frontiers(const std::vector<FrontierView>& frontiers) override;
  void publish_goal(const robot::Pose2& goal) override;
  void publish_ssim(double ssim) override;

 private:
  msg::Header header(const std::string& frame) const;
  std::function<std::string()> frame_;
  std::function<msg::Time()> stamp_;
  dds::Writer<msg::OccupancyGrid> map_;
  dds::Writer<msg::Path> path_;
  dds::Writer<msg::MarkerArray> frontiers_;
  dds::Writer<msg::PoseStamped> goal_;
  dds::Writer<msg::Float32> ssim_;
  std::size_t frontier_markers_ = 0;  ///< how many were published last, to delete the ones no longer there
};

}  // namespace vemx::ros2
