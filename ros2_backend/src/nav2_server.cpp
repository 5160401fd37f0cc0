#include "nav2_server.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

namespace vemx::ros2 {

namespace {
constexpr std::size_t kGoalsKept = 64;  // rclcpp keeps results 15 minutes; the emulator the latest goals
}

Nav2Server::Nav2Server(dds::Participant& p, const std::string& ros_namespace, const std::string& name, std::string frame)
    : frame_(std::move(frame)),
      send_goal_(p, ros_namespace, name, action::kSendGoal),
      get_result_(p, ros_namespace, name, action::kGetResult),
      cancel_(p, ros_namespace, name, action::kCancelGoal),
      feedback_(p, nav2_msgs_action_dds__NavigateToPose_FeedbackMessage__desc, action::action_topic(ros_namespace, name, "feedback"),
                action::kFeedbackQos),
      status_(p, action_msgs_msg_dds__GoalStatusArray__desc, action::action_topic(ros_namespace, name, "status"), action::kStatusQos) {}

Nav2Server::Goal* Nav2Server::find(const action::GoalId& id) {
  for (Goal& g : goals_)
    if (g.id == id) return &g;
  return nullptr;
}

Nav2Server::Goal* Nav2Server::current() {
  if (goals_.empty() || goals_.back().status != action::kExecuting) return nullptr;
  return &goals_.back();
}

bool Nav2Server::running() const { return !goals_.empty() && goals_.back().status == action::kExecuting; }

bool Nav2Server::take_canceled() { return std::exchange(canceled_, false); }

void Nav2Server::answer_result(const msg::RequestHeader& header, std::int8_t status) {
  msg::NavigateToPoseGetResultResponse r{};
  r.rmw_header = header;
  r.status = status;
  r.result.result.structure_needs_at_least_one_member = 0;
  get_result_.reply.write(r);
}

void Nav2Server::end(Goal& g, std::int8_t status) {
  g.status = status;
  status_changed_ = true;
  spdlog::info("nav2 emulator: goal {} {}", action::short_id(g.id), action::status_name(status));
  for (const msg::RequestHeader& h : g.results_waiting) answer_result(h, status);  // the result first, then the status, as rclcpp
  g.results_waiting.clear();
}

void Nav2Server::publish_status() {
  status_changed_ = false;
  std::vector<msg::GoalStatus> list;
  for (const Goal& g : goals_) {
    msg::GoalStatus status{};  // value-initialised: Cyclone copies the padding after `status` onto the wire
    status.goal_info = {action::uuid_of(g.id), g.stamp};
    status.status = g.status;
    list.push_back(status);
  }
  status_.write(msg::GoalStatusArray{dds::sequence_of<dds_sequence_action_msgs_msg_dds__GoalStatus_>(list)});
}

void Nav2Server::on_goal(const msg::NavigateToPoseSendGoalRequest& m, const msg::Time& now, std::optional<AcceptedGoal>& accepted) {
  ++counts_.received;
  const action::GoalId id = action::id_of(m.goal_id);
  const msg::Pose& pose = m.goal.pose.pose;
  const std::string frame = text_of(m.goal.pose.header.frame_id);
  const bool sound = std::isfinite(pose.position.x) && std::isfinite(pose.position.y) && !check_quaternion(pose.orientation, "orientation") &&
                     frame == frame_ && !find(id);
  msg::NavigateToPoseSendGoalResponse reply{};
  reply.rmw_header = m.rmw_header;
  reply.accepted = sound;
  reply.stamp = {0, 0};  // rclcpp_action leaves it unset: the status array carries the time of acceptance
  send_goal_.reply.write(reply);
  if (!sound) {
    ++counts_.rejected;
    spdlog::warn("nav2 emulator: goal {} rejected (frame '{}', the server's is '{}'{})", action::short_id(id), frame, frame_,
                 find(id) ? "; its id is taken" : "");
    return;
  }
  if (Goal* running = current()) {  // Nav2 preempts: the running goal is aborted
    end(*running, action::kAborted);
    ++counts_.preempted;
  }
  Goal g;
  g.id = id;
  g.stamp = now;
  goals_.push_back(g);
  if (goals_.size() > kGoalsKept) goals_.erase(goals_.begin());
  status_changed_ = true;
  accepted = AcceptedGoal{to_pose2(to_isometry(pose)), frame};
  spdlog::info("nav2 emulator: goal {} accepted: ({:.2f}, {:.2f}, {:.2f}) in {}", action::short_id(id), accepted->pose.x_m, accepted->pose.y_m,
               accepted->pose.yaw_rad, frame);
}

void Nav2Server::on_cancel(const msg::CancelGoalRequest& m) {
  const action::GoalId id = action::id_of(m.goal_info.goal_id);
  const bool every = action::is_zero(id) && m.goal_info.stamp.sec == 0 && m.goal_info.stamp.nanosec == 0;
  std::vector<msg::GoalInfo> canceling;
  msg::CancelGoalResponse reply{};
  reply.rmw_header = m.rmw_header;
  reply.return_code = action::kCancelNone;
  Goal* running = current();
  if (running && (every || running->id == id)) {
    canceling.push_back({action::uuid_of(running->id), running->stamp});
    end(*running, action::kCanceled);
    ++counts_.canceled;
    canceled_ = true;
  } else if (!every) {
    reply.return_code = find(id) ? action::kCancelGoalTerminated : action::kCancelUnknownGoal;
  }
  reply.goals_canceling = dds::sequence_of<dds_sequence_action_msgs_msg_dds__GoalInfo_>(canceling);
  cancel_.reply.write(reply);
}

void Nav2Server::on_result(const msg::NavigateToPoseGetResultRequest& m) {
  Goal* g = find(action::id_of(m.goal_id));
  if (!g) return answer_result(m.rmw_header, action::kUnknown);
  if (g->status == action::kExecuting) return g->results_waiting.push_back(m.rmw_header);
  answer_result(m.rmw_header, g->status);
}

std::optional<Nav2Server::AcceptedGoal> Nav2Server::serve(const msg::Time& now) {
  std::optional<AcceptedGoal> accepted;
  // Cancels first: a client replacing its goal cancels the old one, then sends the new.
  cancel_.request.take([&](const msg::CancelGoalRequest& m) { on_cancel(m); });
  send_goal_.request.take([&](const msg::NavigateToPoseSendGoalRequest& m) { on_goal(m, now, accepted); });
  get_result_.request.take([&](const msg::NavigateToPoseGetResultRequest& m) { on_result(m); });
  if (status_changed_) publish_status();
  return accepted;
}

void Nav2Server::feedback(const robot::Pose2& current_pose, double distance_remaining_m, int recoveries, double navigation_time_s,
                          const msg::Time& now) {
  const Goal* g = current();
  if (!g) return;
  msg::NavigateToPoseFeedbackMessage m{};
  m.goal_id = action::uuid_of(g->id);
  m.feedback.current_pose.header = {now, const_cast<char*>(frame_.c_str())};
  m.feedback.current_pose.pose = to_pose_msg(current_pose);
  const msg::Time navigation_time = dds::to_time(navigation_time_s);
  m.feedback.navigation_time = {navigation_time.sec, navigation_time.nanosec};
  m.feedback.estimated_time_remaining = {0, 0};
  m.feedback.number_of_recoveries = std::int16_t(recoveries);
  m.feedback.distance_remaining = float(distance_remaining_m);
  feedback_.write(m);
  ++counts_.feedback;
}

void Nav2Server::finish(std::int8_t status) {
  Goal* g = current();
  if (!g) return;
  end(*g, status);
  ++(status == action::kSucceeded ? counts_.succeeded : counts_.aborted);
  publish_status();
}

}  // namespace vemx::ros2
