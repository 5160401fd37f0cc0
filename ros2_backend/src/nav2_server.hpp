#pragma once
// The emulator's NavigateToPose action server over plain DDS, as rclcpp_action's server (and Nav2's
// bt_navigator behind it) answers on the wire: a new goal is accepted and preempts the running one, which
// is aborted (as Nav2's SimpleActionServer does); a cancel of the running goal, or of every goal (a zero
// id and stamp), cancels it; get_result is answered at once for a goal that is over, when it ends for a
// running one, and with STATUS_UNKNOWN for a goal it does not know; the status of every goal kept is
// published, transient local, at each change. Each reply carries the header of the request it answers.
// Internal to ros2_backend.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "action.hpp"
#include "dds.hpp"
#include "messages.hpp"

namespace vemx::ros2 {

class Nav2Server {
 public:
  /// A goal accepted: its pose in `frame`.
  struct AcceptedGoal {
    robot::Pose2 pose;
    std::string frame;
  };
  struct Counts {
    std::uint64_t received = 0, rejected = 0, succeeded = 0, aborted = 0, canceled = 0, preempted = 0, feedback = 0;
  };

  /// Serves action `name` in `ros_namespace`; goals are accepted in `frame` only (the emulator's global frame).
  Nav2Server(dds::Participant& participant, const std::string& ros_namespace, const std::string& name, std::string frame);
  /// Answers every request waiting; returns the newest goal accepted, if one was.
  std::optional<AcceptedGoal> serve(const msg::Time& now);
  /// A goal is being driven to.
  bool running() const;
  /// The running goal was cancelled since the last call (the robot should stop).
  bool take_canceled();
  void feedback(const robot::Pose2& current, double distance_remaining_m, int recoveries, double navigation_time_s, const msg::Time& now);
  /// The running goal's end: action::kSucceeded or action::kAborted.
  void finish(std::int8_t status);
  const Counts& counts() const { return counts_; }

 private:
  struct Goal {
    action::GoalId id{};
    msg::Time stamp{};  ///< accepted at
    std::int8_t status = action::kExecuting;
    std::vector<msg::RequestHeader> results_waiting;  ///< get_result requests to answer at its end
  };
  Goal* find(const action::GoalId& id);
  Goal* current();
  void end(Goal& goal, std::int8_t status);
  void answer_result(const msg::RequestHeader& header, std::int8_t status);
  void publish_status();
  void on_goal(const msg::NavigateToPoseSendGoalRequest& m, const msg::Time& now, std::optional<AcceptedGoal>& accepted);
  void on_cancel(const msg::CancelGoalRequest& m);
  void on_result(const msg::NavigateToPoseGetResultRequest& m);

  const std::string frame_;
  action::ServiceServer<action::SendGoal> send_goal_;
  action::ServiceServer<action::GetResult> get_result_;
  action::ServiceServer<action::CancelGoal> cancel_;
  dds::Writer<msg::NavigateToPoseFeedbackMessage> feedback_;
  dds::Writer<msg::GoalStatusArray> status_;
  std::vector<Goal> goals_;  ///< the latest, oldest first; the running one, if any, last
  bool canceled_ = false;
  bool status_changed_ = false;  ///< a goal was accepted or ended since the status was last published
  Counts counts_;
};

}  // namespace vemx::ros2
