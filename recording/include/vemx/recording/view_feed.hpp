#pragma once
// A running trial as vemx's view of it (ros2::ViewPublisher): the map and the path travelled once a second
// of robot time, the frontiers with their curiosity bonus at each replan, the goal as it changes, each SSIM.
// One feed for the ROS 2 host's live topics and for recordings.

#include <algorithm>
#include <vector>

#include "vemx/explorer/events.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/ros2_backend/view.hpp"

namespace vemx::recording {

/// Something done at a rate of robot time: due at the first call at or after each period, a quarter of a
/// 10 Hz tick early counting as on time (a lockstep robot's stamps carry rounding).
class Periodic {
 public:
  explicit Periodic(double period_s) : period_s_(period_s) {}
  bool due(double t_s) {
    if (t_s < next_s_ - 0.025) return false;
    next_s_ = std::max(next_s_ + period_s_, t_s + period_s_ - 0.025);
    return true;
  }

 private:
  double period_s_, next_s_ = 0.0;
};

struct ViewRates {
  double map_period_s = 1.0;     ///< /map
  double path_period_s = 1.0;    ///< /vemx/path
  double path_spacing_m = 0.05;  ///< the path keeps a pose every this far (the map's resolution)
};

class ViewFeed {
 public:
  explicit ViewFeed(ros2::ViewPublisher& publisher, ViewRates rates = {})
      : publisher_(publisher), rates_(rates), map_due_(rates.map_period_s), path_due_(rates.path_period_s) {}
  /// The trial whose controller the map and frontiers come from; it outlives the feed's use.
  void attach(const explorer::Trial& trial) { trial_ = &trial; }
  /// One event to the publisher (may throw what the publisher throws).
  void on_event(const explorer::TrialEvent& event);

 private:
  ros2::ViewPublisher& publisher_;
  ViewRates rates_;
  const explorer::Trial* trial_ = nullptr;
  std::vector<robot::Pose2> path_;
  Periodic map_due_, path_due_;
};

}  // namespace vemx::recording
