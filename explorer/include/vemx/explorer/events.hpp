#pragma once
// What a running trial tells its observers (server streams, recorders, progress lines).

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "vemx/planner/grid.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::explorer {

struct PoseEvent {
  robot::Pose2 pose;
  robot::Twist twist;
};
struct RoomEvent {
  enum class What { entered, left, explored } what;
  std::string room_id;
  std::string kind;
  bool anomalous = false;
};
struct GoalEvent {
  planner::Point2 goal;
  double cost = 0.0;
  int frontiers = 0;
};
struct FrontiersEvent {
  std::vector<planner::Point2> centroids;
  std::vector<double> costs;
};
struct CoverageEvent {
  double coverage_m2 = 0.0;
};
struct BumpEvent {
  std::uint32_t bumps = 0;
};
struct SsimEvent {
  double ssim = 0.0;
  std::vector<double> frame_ssim;
};
/// The newest camera frame and the memory's reconstruction of it, 8-bit grey.
struct FramesEvent {
  int width = 0, height = 0;
  std::vector<std::uint8_t> frame, reconstruction;
};
struct ModelSwapEvent {
  std::string model_id;
};
struct EndEvent {
  std::string reason;  ///< time_limit, explored, stopped, stuck, interrupted
};

struct TrialEvent {
  int tick = 0;
  double t_s = 0.0;
  std::variant<PoseEvent, RoomEvent, GoalEvent, FrontiersEvent, CoverageEvent, BumpEvent, SsimEvent, FramesEvent, ModelSwapEvent, EndEvent> body;
};

/// Receives events on the trial's own thread; must return quickly and never throw.
class TrialObserver {
 public:
  virtual ~TrialObserver() = default;
  virtual void on_event(const TrialEvent& event) = 0;
  /// Each tick's observation as the robot gave it (robot clock in obs.stamp_s), before that tick's events: what
  /// a recorder stores. `t_s` is robot time since the start.
  virtual void on_observation(int /*tick*/, double /*t_s*/, const robot::Observation& /*obs*/) {}
};

}  // namespace vemx::explorer
