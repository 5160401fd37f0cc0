// vemx's NavigateToPose client against the emulator's server, each on a participant of its own as on the
// wire, and against a rogue peer: goals accepted, followed and ended as rclcpp_action's server ends them, a
// new goal cancelling the running one, a goal cancelled before it was accepted, a refusal, a server that
// never answers, and messages that match nothing vemx sent (counted by reason, and survived).

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <thread>

#include "../support/dds_loopback.hpp"
#include "action.hpp"
#include "nav2_client.hpp"
#include "nav2_server.hpp"

namespace vemx::ros2 {
namespace {

using namespace std::chrono_literals;

/// A client and (unless `with_server` is false) a server on one domain; pump() runs both until a condition holds.
struct Rig {
  explicit Rig(int domain, bool with_server = true, double answer_timeout_s = 5.0)
      : client_side((test::use_loopback_dds(), domain)), server_side(domain), config(config_with(answer_timeout_s)) {
    client.emplace(
        client_side, config, [this](const std::string& reason, const std::string&) { ++rejected[reason]; },
        [this](const std::string& name, const char*) { ++heard[name]; });
    if (with_server) server.emplace(server_side, "", "navigate_to_pose", "odom");
  }
  static Ros2Config config_with(double answer_timeout_s) {
    Ros2Config c;
    c.nav2_answer_timeout_s = answer_timeout_s;
    return c;
  }
  /// Serves and takes until `done` (true) or 5 s (false); the goals the server accepted on the way.
  bool pump(const std::function<bool()>& done) {
    for (auto until = std::chrono::steady_clock::now() + 5s; std::chrono::steady_clock::now() < until;) {
      if (server)
        if (std::optional<Nav2Server::AcceptedGoal> g = server->serve({1, 0})) accepted.push_back(*g);
      client->take(std::chrono::steady_clock::now());
      if (done()) return true;
      std::this_thread::sleep_for(2ms);
    }
    return false;
  }
  bool matched() {
    return pump([&] { return client->missing().empty(); });
  }
  robot::GoalState state() const { return client->progress().state; }

  dds::Participant client_side, server_side;
  Ros2Config config;
  std::map<std::string, int> rejected, heard;
  std::optional<Nav2Client> client;
  std::optional<Nav2Server> server;
  std::vector<Nav2Server::AcceptedGoal> accepted;
};

TEST(Nav2Action, AGoalIsAcceptedFollowedAndSucceeds) {
  Rig rig(81);
  ASSERT_TRUE(rig.matched()) << rig.client->missing();
  EXPECT_EQ(rig.client->send_goal({1.5, -2.0, 0.5}, "odom", {7, 0}), 1u);
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::active; }));
  ASSERT_EQ(rig.accepted.size(), 1u);
  EXPECT_NEAR(rig.accepted[0].pose.x_m, 1.5, 1e-12);
  EXPECT_NEAR(rig.accepted[0].pose.y_m, -2.0, 1e-12);
  EXPECT_NEAR(rig.accepted[0].pose.yaw_rad, 0.5, 1e-12);
  EXPECT_EQ(rig.accepted[0].frame, "odom");
  rig.server->feedback({1.0, -1.0, 0.0}, 3.5, 2, 1.25, {8, 0});
  ASSERT_TRUE(rig.pump([&] { return rig.client->progress().distance_remaining_m.has_value(); }));
  EXPECT_EQ(*rig.client->progress().distance_remaining_m, 3.5);
  EXPECT_EQ(rig.client->progress().recoveries, 2);
  rig.server->finish(action::kSucceeded);
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::succeeded; }));
  const robot::NavigationCounts& c = rig.client->counts();
  EXPECT_EQ(c.goals_sent, 1u);
  EXPECT_EQ(c.succeeded, 1u);
  EXPECT_EQ(c.aborted + c.rejected + c.canceled + c.cancels_sent, 0u);
  EXPECT_EQ(c.recoveries, 2u);
  ASSERT_TRUE(c.first_feedback_s.has_value());
  EXPECT_GT(*c.first_feedback_s, 0.0);
  EXPECT_EQ(rig.rejected, (std::map<std::string, int>{}));
  EXPECT_EQ(rig.heard["/navigate_to_pose/_action/send_goal"], 1);
  EXPECT_EQ(rig.heard["/navigate_to_pose/_action/get_result"], 1);
  EXPECT_GE(rig.heard["/navigate_to_pose/_action/status"], 2);  // executing, succeeded
}

TEST(Nav2Action, ANewGoalCancelsTheRunningOneFirst) {
  Rig rig(82);
  ASSERT_TRUE(rig.matched());
  rig.client->send_goal({1, 1, 0}, "odom", {1, 0});
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::active; }));
  EXPECT_EQ(rig.client->send_goal({2, 2, 0}, "odom", {2, 0}), 2u);
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::active && rig.client->counts().canceled == 1; }));
  EXPECT_EQ(rig.accepted.size(), 2u);
  EXPECT_TRUE(rig.server->take_canceled());
  EXPECT_EQ(rig.server->counts().canceled, 1u);
  EXPECT_EQ(rig.server->counts().preempted, 0u) << "the cancel came before the new goal";
  EXPECT_EQ(rig.client->counts().cancels_sent, 1u);
  EXPECT_EQ(rig.client->progress().goal, 2u);
  EXPECT_EQ(rig.rejected, (std::map<std::string, int>{}));
}

TEST(Nav2Action, AGoalCancelledBeforeItIsAcceptedIsCancelledOnceAccepted) {
  Rig rig(83);
  ASSERT_TRUE(rig.matched());
  rig.client->send_goal({1, 1, 0}, "odom", {1, 0});
  rig.client->cancel_goal();  // still `sent`
  EXPECT_EQ(rig.client->counts().cancels_sent, 0u);
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::canceled; }));
  EXPECT_EQ(rig.client->counts().cancels_sent, 1u);
  EXPECT_EQ(rig.server->counts().canceled, 1u);
}

TEST(Nav2Action, AGoalInAnotherFrameIsRejected) {
  Rig rig(84);
  ASSERT_TRUE(rig.matched());
  rig.client->send_goal({1, 1, 0}, "map", {1, 0});
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::rejected; }));
  EXPECT_EQ(rig.client->counts().rejected, 1u);
  EXPECT_EQ(rig.server->counts().rejected, 1u);
  EXPECT_TRUE(rig.accepted.empty());
}

TEST(Nav2Action, AGoalNobodyAnswersIsRejectedAfterTheTimeout) {
  Rig rig(85, false, 0.2);
  EXPECT_EQ(rig.client->missing(), "the NavigateToPose action server /navigate_to_pose");
  rig.client->send_goal({1, 1, 0}, "odom", {1, 0});
  std::this_thread::sleep_for(300ms);
  rig.client->take(std::chrono::steady_clock::now());
  EXPECT_EQ(rig.state(), robot::GoalState::rejected);
  EXPECT_EQ(rig.rejected, (std::map<std::string, int>{{"send_goal: no answer from /navigate_to_pose within 0.2 s", 1}}));
}

TEST(Nav2Action, MessagesThatMatchNothingVemxSentAreCountedByReasonAndSurvived) {
  Rig rig(86);
  // A rogue peer: it reads the client's requests to learn its id, and answers and reports what vemx never asked.
  dds::Participant rogue(86);
  action::ServiceServer<action::SendGoal> send_goal(rogue, "", "navigate_to_pose", action::kSendGoal);
  dds::Reader<msg::NavigateToPoseSendGoalRequest>& requests = send_goal.request;
  dds::Writer<msg::NavigateToPoseSendGoalResponse>& replies = send_goal.reply;
  dds::Writer<msg::NavigateToPoseFeedbackMessage> feedback(rogue, nav2_msgs_action_dds__NavigateToPose_FeedbackMessage__desc,
                                                           action::action_topic("", "navigate_to_pose", "feedback"), action::kFeedbackQos);
  dds::Writer<msg::GoalStatusArray> status(rogue, action_msgs_msg_dds__GoalStatusArray__desc, action::action_topic("", "navigate_to_pose", "status"),
                                           action::kStatusQos);
  ASSERT_TRUE(rig.matched());
  ASSERT_TRUE(rig.pump([&] { return replies.matched_readers() > 0 && feedback.matched_readers() > 0 && status.matched_readers() > 0; }));
  rig.client->send_goal({1, 1, 0}, "odom", {1, 0});
  std::optional<msg::RequestHeader> header;
  ASSERT_TRUE(rig.pump([&] {
    requests.take([&](const msg::NavigateToPoseSendGoalRequest& m) { header = m.rmw_header; });
    return header.has_value() && rig.state() == robot::GoalState::active;
  }));
  replies.write({{header->guid, header->seq + 100}, true, {0, 0}});  // ours, to no request waiting
  replies.write({{header->guid + 1, header->seq}, true, {0, 0}});    // another client's: not ours to count
  msg::NavigateToPoseFeedbackMessage stray{};
  stray.goal_id.uuid[0] = 0xab;
  feedback.write(stray);
  std::vector<msg::GoalStatus> foreign{{{stray.goal_id, {3, 0}}, action::kExecuting}};
  const msg::GoalStatusArray foreign_status{dds::sequence_of<dds_sequence_action_msgs_msg_dds__GoalStatus_>(foreign)};
  status.write(foreign_status);
  status.write(foreign_status);  // every array lists every goal: each foreign goal counts once
  const std::map<std::string, int> expected{{"send_goal reply: answers no request vemx is waiting on", 1},
                                            {"feedback: for a goal vemx never sent", 1},
                                            {"status: a goal vemx never sent", 1}};
  rig.pump([&] { return rig.rejected.size() == expected.size() && rig.heard["/navigate_to_pose/_action/status"] >= 3; });
  std::this_thread::sleep_for(100ms);
  rig.pump([] { return true; });
  EXPECT_EQ(rig.rejected, expected);
  // The goal is still followed to its end.
  rig.server->finish(action::kAborted);
  ASSERT_TRUE(rig.pump([&] { return rig.state() == robot::GoalState::aborted; }));
  EXPECT_EQ(rig.client->counts().aborted, 1u);
}

TEST(Nav2Action, EveryGoalAcceptedIsInAStatusArrayAlsoPastTheGoalsTheServerKeeps) {
  Rig rig(87);
  dds::Reader<msg::GoalStatusArray> status(rig.client_side, action_msgs_msg_dds__GoalStatusArray__desc,
                                           action::action_topic("", "navigate_to_pose", "status"), action::kStatusQos);
  ASSERT_TRUE(rig.matched());
  ASSERT_TRUE(rig.pump([&] { return status.matched_writers() > 0; }));
  // The server keeps its latest 64 goals: from the 65th on, each new goal replaces its oldest.
  for (int i = 0; i < 70; ++i) {
    rig.client->send_goal({double(i), 0.0, 0.0}, "odom", {1, 0});
    bool listed = false;  // a status array ending with the new goal executing
    ASSERT_TRUE(rig.pump([&] {
      status.take([&](const msg::GoalStatusArray& m) {
        listed = listed || (m.status_list._length > 0 && m.status_list._buffer[m.status_list._length - 1].status == action::kExecuting &&
                            rig.accepted.size() == std::size_t(i + 1));
      });
      return listed;
    })) << "no status array listed goal "
        << i + 1 << " as executing";
  }
}

}  // namespace
}  // namespace vemx::ros2
