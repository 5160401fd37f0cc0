#pragma once
// vemx's client of Nav2's NavigateToPose action over plain DDS, as rclcpp_action's client is on the wire:
// a goal is sent (send_goal), its result asked for once accepted (get_result), the goal before it cancelled
// (cancel_goal); feedback and status follow it. Replies are matched to requests by the request header
// (this client's id, the sequence number); what matches nothing vemx sent (a reply to no request, feedback
// or status of a goal vemx never sent) is counted by reason through `reject` and dropped.
//
// Not thread-safe: its owner (Ros2Robot) calls it under its own lock, the receive thread take() and the
// trial's thread the rest.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "action.hpp"
#include "dds.hpp"
#include "messages.hpp"
#include "vemx/robot/navigator.hpp"
#include "vemx/ros2_backend/config.hpp"

namespace vemx::ros2 {

class Nav2Client {
 public:
  using SteadyClock = std::chrono::steady_clock;
  /// Counts a message that cannot be used: the reason it is counted by, the values for the log.
  using Reject = std::function<void(const std::string& reason, const std::string& detail)>;
  /// Counts a message heard or sent: its topic's or service's ROS 2 name ("/navigate_to_pose/_action/feedback")
  /// and type.
  using Heard = std::function<void(const std::string& dds_topic, const char* type)>;

  Nav2Client(dds::Participant& participant, const Ros2Config& config, Reject reject, Heard heard);
  /// The readers a receive loop waits on.
  std::vector<dds_entity_t> readers() const;
  /// What of the action server is not matched yet ("" once every request has a reader and every reply,
  /// the feedback and the status a writer).
  std::string missing() const;
  /// Takes every reply, feedback and status waiting, and rejects goals unanswered for too long.
  void take(SteadyClock::time_point now);

  /// Sends `goal` in `frame`, stamped `stamp`, after cancelling the running goal; returns its number.
  std::uint64_t send_goal(const robot::Pose2& goal, const std::string& frame, const msg::Time& stamp);
  /// Cancels the running goal (at once, or as soon as it is accepted); a goal already over is left.
  void cancel_goal();
  robot::GoalProgress progress() const;
  const robot::NavigationCounts& counts() const { return counts_; }
  /// Waits up to `timeout` for the server to acknowledge what was sent (a cancel at shutdown).
  void flush(std::chrono::milliseconds timeout) const;
  const std::string& action_name() const { return action_name_; }

 private:
  struct Goal {
    std::uint64_t number = 0;
    action::GoalId id{};
    robot::GoalState state = robot::GoalState::sent;
    std::optional<double> distance_remaining_m;
    int recoveries = 0;
    SteadyClock::time_point sent_at;
    bool cancel_when_accepted = false;
  };
  Goal* goal_with(const action::GoalId& id);
  Goal* goal_numbered(std::uint64_t number);
  /// The goal's end (succeeded, aborted, rejected or canceled): its state and the counts, once.
  void finish(Goal& goal, robot::GoalState state);
  /// Writes `m` after the request header (the service's client id, the next sequence number) and keeps the
  /// request waiting for its reply, on behalf of goal `goal_number`.
  template <typename S>
  void request(action::ServiceClient<S>& service, typename S::Request& m, std::map<std::int64_t, std::uint64_t>& waiting, std::uint64_t goal_number);
  void request_result(Goal& goal);
  void request_cancel(Goal& goal);
  void on_send_goal_reply(const msg::NavigateToPoseSendGoalResponse& m);
  void on_result_reply(const msg::NavigateToPoseGetResultResponse& m);
  void on_cancel_reply(const msg::CancelGoalResponse& m);
  void on_feedback(const msg::NavigateToPoseFeedbackMessage& m);
  void on_status(const msg::GoalStatusArray& m);
  /// A reply's header: false, silently, for another client's reply (every client of a service reads the
  /// same reply topic); false, counted, for one of ours that answers no request waiting.
  bool ours(const msg::RequestHeader& header, std::uint64_t guid, std::map<std::int64_t, std::uint64_t>& waiting, const char* service,
            std::uint64_t& goal_number);

  const std::string action_name_;  ///< its ROS 2 name, for messages
  const double answer_timeout_s_;
  Reject reject_;
  Heard heard_;
  action::ServiceClient<action::SendGoal> send_goal_;
  action::ServiceClient<action::GetResult> get_result_;
  action::ServiceClient<action::CancelGoal> cancel_;
  const std::string feedback_name_, status_name_;  ///< the topics' ROS 2 names
  dds::Reader<msg::NavigateToPoseFeedbackMessage> feedback_;
  dds::Reader<msg::GoalStatusArray> status_;

  std::mt19937_64 rng_;
  std::int64_t next_seq_ = 0;
  std::map<std::int64_t, std::uint64_t> waiting_accept_, waiting_result_, waiting_cancel_;  ///< request seq -> goal number
  std::vector<Goal> goals_;  ///< the latest goals, oldest first (kept for their late replies)
  robot::NavigationCounts counts_;
  std::set<action::GoalId> foreign_goals_;  ///< goals in the status that vemx did not send, counted once each
};

}  // namespace vemx::ros2
