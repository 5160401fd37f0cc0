#include "nav2_client.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

namespace vemx::ros2 {

namespace {

constexpr std::size_t kGoalsKept = 4096;  // a trial's goals: late replies and status of older goals are still recognised

double seconds_between(Nav2Client::SteadyClock::time_point a, Nav2Client::SteadyClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

Nav2Client::Nav2Client(dds::Participant& p, const Ros2Config& config, Reject reject, Heard heard)
    : action_name_(dds::topic_name(config.ros_namespace, config.nav2_action).substr(2)),
      answer_timeout_s_(config.nav2_answer_timeout_s),
      reject_(std::move(reject)),
      heard_(std::move(heard)),
      send_goal_(p, config.ros_namespace, config.nav2_action, action::kSendGoal),
      get_result_(p, config.ros_namespace, config.nav2_action, action::kGetResult),
      cancel_(p, config.ros_namespace, config.nav2_action, action::kCancelGoal),
      feedback_name_(action::service_ros_name(config.ros_namespace, config.nav2_action, "feedback")),
      status_name_(action::service_ros_name(config.ros_namespace, config.nav2_action, "status")),
      feedback_(p, nav2_msgs_action_dds__NavigateToPose_FeedbackMessage__desc,
                action::action_topic(config.ros_namespace, config.nav2_action, "feedback"), action::kFeedbackQos),
      status_(p, action_msgs_msg_dds__GoalStatusArray__desc, action::action_topic(config.ros_namespace, config.nav2_action, "status"),
              action::kStatusQos),
      rng_(std::random_device{}()) {}

std::vector<dds_entity_t> Nav2Client::readers() const {
  return {send_goal_.reply.id(), get_result_.reply.id(), cancel_.reply.id(), feedback_.id(), status_.id()};
}

std::string Nav2Client::missing() const {
  const bool requests =
      send_goal_.request.matched_readers() > 0 && get_result_.request.matched_readers() > 0 && cancel_.request.matched_readers() > 0;
  const bool replies = send_goal_.reply.matched_writers() > 0 && get_result_.reply.matched_writers() > 0 && cancel_.reply.matched_writers() > 0;
  if (requests && replies && feedback_.matched_writers() > 0 && status_.matched_writers() > 0) return "";
  return "the NavigateToPose action server " + action_name_;
}

Nav2Client::Goal* Nav2Client::goal_with(const action::GoalId& id) {
  for (Goal& g : goals_)
    if (g.id == id) return &g;
  return nullptr;
}

Nav2Client::Goal* Nav2Client::goal_numbered(std::uint64_t number) {
  for (Goal& g : goals_)
    if (g.number == number) return &g;
  return nullptr;
}

std::uint64_t Nav2Client::send_goal(const robot::Pose2& pose, const std::string& frame, const msg::Time& stamp) {
  cancel_goal();
  Goal goal;
  goal.number = ++counts_.goals_sent;
  goal.id = action::random_goal_id(rng_);
  goal.sent_at = SteadyClock::now();
  msg::NavigateToPoseSendGoalRequest m{};
  m.goal_id = action::uuid_of(goal.id);
  m.goal.pose.header = {stamp, const_cast<char*>(frame.c_str())};
  m.goal.pose.pose = to_pose_msg(pose);
  static char kDefaultTree[] = "";  // the navigator's default behaviour tree
  m.goal.behavior_tree = kDefaultTree;
  request(send_goal_, m, waiting_accept_, goal.number);
  spdlog::debug("ros2: goal {} ({}) to {}: ({:.2f}, {:.2f}, {:.2f}) in {}", goal.number, action::short_id(goal.id), action_name_, pose.x_m, pose.y_m,
                pose.yaw_rad, frame);
  goals_.push_back(goal);
  if (goals_.size() > kGoalsKept) goals_.erase(goals_.begin());
  return goal.number;
}

void Nav2Client::cancel_goal() {
  if (goals_.empty()) return;
  Goal& g = goals_.back();
  if (robot::is_final(g.state) || g.cancel_when_accepted) return;
  if (g.state == robot::GoalState::sent)
    g.cancel_when_accepted = true;  // a goal not yet accepted is cancelled as soon as it is
  else
    request_cancel(g);
}

template <typename S>
void Nav2Client::request(action::ServiceClient<S>& service, typename S::Request& m, std::map<std::int64_t, std::uint64_t>& waiting,
                         std::uint64_t goal_number) {
  m.rmw_header = {service.guid, ++next_seq_};
  service.request.write(m);
  heard_(service.ros_name, service.ros_type);
  waiting[m.rmw_header.seq] = goal_number;
}

void Nav2Client::request_cancel(Goal& g) {
  g.cancel_when_accepted = true;  // asked once
  msg::CancelGoalRequest m{};
  m.goal_info = {action::uuid_of(g.id), {0, 0}};  // this goal only, whenever it was accepted
  request(cancel_, m, waiting_cancel_, g.number);
  ++counts_.cancels_sent;
}

void Nav2Client::request_result(Goal& g) {
  msg::NavigateToPoseGetResultRequest m{};
  m.goal_id = action::uuid_of(g.id);
  request(get_result_, m, waiting_result_, g.number);
}

void Nav2Client::finish(Goal& g, robot::GoalState state) {
  if (robot::is_final(g.state)) return;
  g.state = state;
  std::uint64_t* const ends = state == robot::GoalState::succeeded  ? &counts_.succeeded
                              : state == robot::GoalState::aborted  ? &counts_.aborted
                              : state == robot::GoalState::rejected ? &counts_.rejected
                                                                    : &counts_.canceled;
  ++*ends;
  counts_.recoveries += std::uint64_t(g.recoveries);
  spdlog::debug("ros2: goal {} ({}) {}", g.number, action::short_id(g.id), robot::to_string(state));
}

bool Nav2Client::ours(const msg::RequestHeader& header, std::uint64_t guid, std::map<std::int64_t, std::uint64_t>& waiting, const char* service,
                      std::uint64_t& goal_number) {
  if (header.guid != guid) return false;  // another client's
  const auto it = waiting.find(header.seq);
  if (it == waiting.end()) {
    reject_(std::string(service) + " reply: answers no request vemx is waiting on", "sequence number " + std::to_string(header.seq));
    return false;
  }
  goal_number = it->second;
  waiting.erase(it);
  return true;
}

void Nav2Client::on_send_goal_reply(const msg::NavigateToPoseSendGoalResponse& m) {
  std::uint64_t number = 0;
  if (!ours(m.rmw_header, send_goal_.guid, waiting_accept_, "send_goal", number)) return;
  Goal* g = goal_numbered(number);
  if (!g || g->state != robot::GoalState::sent) return;  // long gone, or timed out already
  if (!m.accepted) return finish(*g, robot::GoalState::rejected);
  g->state = robot::GoalState::active;
  request_result(*g);
  if (g->cancel_when_accepted) request_cancel(*g);
}

void Nav2Client::on_result_reply(const msg::NavigateToPoseGetResultResponse& m) {
  std::uint64_t number = 0;
  if (!ours(m.rmw_header, get_result_.guid, waiting_result_, "get_result", number)) return;
  Goal* g = goal_numbered(number);
  if (!g) return;
  switch (m.status) {
    case action::kSucceeded:
      return finish(*g, robot::GoalState::succeeded);
    case action::kCanceled:
      return finish(*g, robot::GoalState::canceled);
    case action::kAborted:
      return finish(*g, robot::GoalState::aborted);
    default:  // STATUS_UNKNOWN: the server does not know the goal (restarted, or its result expired)
      reject_("get_result reply: status " + std::to_string(int(m.status)) + " is no goal's end", "goal " + action::short_id(g->id));
      return finish(*g, robot::GoalState::aborted);
  }
}

void Nav2Client::on_cancel_reply(const msg::CancelGoalResponse& m) {
  std::uint64_t number = 0;
  if (!ours(m.rmw_header, cancel_.guid, waiting_cancel_, "cancel_goal", number)) return;
  if (m.return_code != action::kCancelNone && m.return_code != action::kCancelGoalTerminated)
    reject_("cancel_goal reply: refused with return_code " + std::to_string(int(m.return_code)), "goal number " + std::to_string(number));
}

void Nav2Client::on_feedback(const msg::NavigateToPoseFeedbackMessage& m) {
  heard_(feedback_name_, "nav2_msgs/action/NavigateToPose_FeedbackMessage");
  Goal* g = goal_with(action::id_of(m.goal_id));
  if (!g) return reject_("feedback: for a goal vemx never sent", "goal " + action::short_id(action::id_of(m.goal_id)));
  if (robot::is_final(g->state)) return;
  const float d = m.feedback.distance_remaining;
  if (!std::isfinite(d) || d < 0) return reject_("feedback: distance_remaining is not a distance", std::to_string(d));
  if (!g->distance_remaining_m && g->number == 1) counts_.first_feedback_s = seconds_between(g->sent_at, SteadyClock::now());
  g->distance_remaining_m = double(d);
  g->recoveries = std::max(g->recoveries, int(m.feedback.number_of_recoveries));
  if (g->state == robot::GoalState::sent) g->state = robot::GoalState::active;
}

void Nav2Client::on_status(const msg::GoalStatusArray& m) {
  heard_(status_name_, "action_msgs/msg/GoalStatusArray");
  for (std::uint32_t i = 0; i < m.status_list._length; ++i) {
    const msg::GoalStatus& s = m.status_list._buffer[i];
    const action::GoalId id = action::id_of(s.goal_info.goal_id);
    Goal* g = goal_with(id);
    if (!g) {  // each such goal counted once: every status array lists every goal the server still keeps
      if (foreign_goals_.insert(id).second)
        reject_("status: a goal vemx never sent", "goal " + action::short_id(id) + ", status " + std::to_string(int(s.status)));
      continue;
    }
    // The result's reply is what ends a goal; the status only says it runs.
    if ((s.status == action::kAccepted || s.status == action::kExecuting) && g->state == robot::GoalState::sent) g->state = robot::GoalState::active;
  }
}

void Nav2Client::take(SteadyClock::time_point now) {
  send_goal_.reply.take([&](const msg::NavigateToPoseSendGoalResponse& m) { on_send_goal_reply(m); });
  get_result_.reply.take([&](const msg::NavigateToPoseGetResultResponse& m) { on_result_reply(m); });
  cancel_.reply.take([&](const msg::CancelGoalResponse& m) { on_cancel_reply(m); });
  feedback_.take([&](const msg::NavigateToPoseFeedbackMessage& m) { on_feedback(m); });
  status_.take([&](const msg::GoalStatusArray& m) { on_status(m); });
  for (Goal& g : goals_)
    if (g.state == robot::GoalState::sent && seconds_between(g.sent_at, now) > answer_timeout_s_) {
      reject_("send_goal: no answer from " + action_name_ + " within " + fields::format_number(answer_timeout_s_) + " s",
              "goal " + action::short_id(g.id));
      std::erase_if(waiting_accept_, [&](const auto& w) { return w.second == g.number; });
      finish(g, robot::GoalState::rejected);
    }
}

robot::GoalProgress Nav2Client::progress() const {
  if (goals_.empty()) return {};
  const Goal& g = goals_.back();
  return {g.number, g.state, g.distance_remaining_m, g.recoveries};
}

void Nav2Client::flush(std::chrono::milliseconds timeout) const { cancel_.request.wait_for_acks(timeout); }

}  // namespace vemx::ros2
