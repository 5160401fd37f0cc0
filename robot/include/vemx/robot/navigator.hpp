#pragma once
// A robot that drives itself to goals (Nav2's NavigateToPose): the explorer still chooses every goal, and
// the navigator plans, drives and recovers on its own. A robot offers one through Robot::navigator(); a
// robot driven by velocity commands offers none.

#include <cstdint>
#include <optional>

#include "vemx/robot/types.hpp"

namespace vemx::robot {

/// Where the latest goal stands (Nav2's GoalStatus values, and what comes before an answer). to_string()
/// names them in this order.
enum class GoalState {
  none,       ///< no goal sent yet
  sent,       ///< sent, not yet answered
  active,     ///< accepted and being driven to
  succeeded,  ///< reached
  canceled,   ///< cancelled (by vemx, or by someone else)
  aborted,    ///< the navigator gave up on it (no path, no progress after its recoveries)
  rejected,   ///< refused, or never answered
};
const char* to_string(GoalState state);
/// succeeded, canceled, aborted and rejected: the goal is over.
bool is_final(GoalState state);

/// The latest goal, as the navigator last reported it.
struct GoalProgress {
  std::uint64_t goal = 0;  ///< which: the number send_goal() returned, 0 for none
  GoalState state = GoalState::none;
  std::optional<double> distance_remaining_m;  ///< from the navigator's feedback, once there is some
  int recoveries = 0;                          ///< the navigator's recoveries on the way to this goal
};

/// What a navigator did over a trial, for its report.
struct NavigationCounts {
  std::uint64_t goals_sent = 0, succeeded = 0, aborted = 0, rejected = 0, canceled = 0;
  std::uint64_t cancels_sent = 0;          ///< cancel requests vemx sent (a replan choosing another goal, the trial's end)
  std::uint64_t recoveries = 0;            ///< the navigator's recoveries, over every goal
  std::optional<double> first_feedback_s;  ///< seconds from the first goal sent to its first feedback
};

class Navigator {
 public:
  virtual ~Navigator() = default;
  /// Sends `goal` (in the frame of the robot's pose, facing yaw_rad) after cancelling the running goal, if
  /// any; returns the goal's number (1, 2, ...).
  virtual std::uint64_t send_goal(const Pose2& goal) = 0;
  /// Cancels the running goal, if one is running; a goal already over is left as it is.
  virtual void cancel_goal() = 0;
  virtual GoalProgress progress() const = 0;
  virtual NavigationCounts counts() const = 0;
};

}  // namespace vemx::robot
