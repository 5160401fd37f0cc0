// The exploration controller's sub-states, one transition at a time, on hand-built grids with a scripted
// robot (tests/support/scripted_robot.hpp): a robot that obeys exactly, that a test can hold in place, freeze
// or bump, in a world drawn as an occupancy grid, seen through a ray-cast laser.
#include "vemx/planner/exploration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "../support/ascii_grid.hpp"
#include "../support/scripted_robot.hpp"

using namespace vemx;
using planner::ExplorationPhase;
using planner::ExplorationStatus;

namespace {

constexpr double kTurn = 2.0 * std::numbers::pi;

/// A closed 6 x 1.5 m hall; from its west end (x 0.5) the 3.5 m laser leaves its east end unseen.
planner::OccupancyGrid hall() { return test::walled_room(120, 30); }
/// A closed 10 x 1.5 m hall; from its middle both ends are unseen.
planner::OccupancyGrid long_hall() { return test::walled_room(200, 30); }
/// A closed 2 x 1.5 m room: the first scan sees all of it.
planner::OccupancyGrid small_room() { return test::walled_room(40, 30); }
/// A 4 x 3 m U: two 1.4 m halls, one above the other, joined at the east end (x 2.8 to 3.95). From the
/// west end of the lower hall, the upper one's west part is hidden behind the wall between them: a
/// frontier that stays near the corner while the robot drives towards it, so that it makes progress.
/// (In a straight hall longer than the laser's range the frontier recedes as fast as the robot drives.)
planner::OccupancyGrid u_hall() {
  std::vector<std::string> rows;
  for (int r = 0; r < 60; ++r) {
    std::string row(80, r == 0 || r == 59 ? '#' : '.');
    row.front() = row.back() = '#';
    if (r == 29) std::fill(row.begin(), row.begin() + 56, '#');
    rows.push_back(row);
  }
  return test::ascii_grid(rows);
}

const robot::Pose2 kWestEnd{0.5, 0.75, 0.0};

/// The robot and the controller in a closed loop at 10 Hz, recording each phase entered.
struct Loop {
  test::ScriptedRobot robot;
  planner::ExplorationController controller;
  robot::Observation obs;
  planner::ExplorationStep step;
  std::vector<ExplorationPhase> phases;  ///< each phase seen after an update, repeats collapsed
  int goal_changes = 0, replans = 0, recoveries_started = 0;

  Loop(planner::OccupancyGrid world, robot::Pose2 start, planner::ExplorationConfig config = {})
      : robot(std::move(world), start), controller(config, robot.limits()) {}

  void tick() {
    obs = robot.observe();
    step = controller.update(obs);
    if (phases.empty() || phases.back() != controller.phase()) phases.push_back(controller.phase());
    goal_changes += step.goal_changed;
    replans += step.replanned;
    recoveries_started += step.recovery_started;
    robot.command(step.command);
    robot.advance(0.1);
  }
  /// Ticks until `done()` holds after a tick, for at most `max_s` of robot time; whether it did.
  template <class Done>
  bool run_until(Done done, double max_s) {
    for (const double end = robot.now_s() + max_s; robot.now_s() < end;) {
      tick();
      if (done()) return true;
    }
    return false;
  }
  bool run_until_phase_is_not(ExplorationPhase phase, double max_s) {
    return run_until([&] { return controller.phase() != phase; }, max_s);
  }
  bool run_until_phase(ExplorationPhase phase, double max_s) {
    return run_until([&] { return controller.phase() == phase; }, max_s);
  }
  /// The time of the last tick (the observation the controller last saw).
  double t() const { return obs.stamp_s; }
};

std::string names(const std::vector<ExplorationPhase>& phases) {
  std::string s;
  for (const ExplorationPhase p : phases) s += std::string(s.empty() ? "" : " ") + planner::to_string(p);
  return s;
}

double distance(const robot::Pose2& a, const robot::Pose2& b) { return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m); }
double distance(planner::Point2 a, const robot::Pose2& b) { return std::hypot(a.x - b.x_m, a.y - b.y_m); }

/// The yaw turned (absolute, summed) until `done()` holds.
template <class Done>
double turned_until(Loop& loop, Done done, double max_s) {
  double turned = 0.0, yaw = loop.robot.pose().yaw_rad;
  loop.run_until(
      [&] {
    turned += std::abs(robot::normalize_angle(loop.robot.pose().yaw_rad - yaw));
    yaw = loop.robot.pose().yaw_rad;
    return done();
      },
      max_s);
  return turned;
}

}  // namespace

TEST(ExplorationPhase, EachPhaseHasItsOwnNameAndACoarseStatus) {
  const ExplorationPhase all[] = {
      ExplorationPhase::initial_turn,      ExplorationPhase::exploring, ExplorationPhase::recovery_backing, ExplorationPhase::recovery_turning,
      ExplorationPhase::confirming_finish, ExplorationPhase::returning, ExplorationPhase::finished,         ExplorationPhase::stuck};
  std::set<std::string> seen;
  for (const ExplorationPhase p : all) seen.insert(planner::to_string(p));
  EXPECT_EQ(seen.size(), std::size(all));
  EXPECT_STREQ(planner::to_string(ExplorationPhase::recovery_backing), "recovery_backing");
  EXPECT_EQ(planner::status_of(ExplorationPhase::initial_turn), ExplorationStatus::exploring) << "looking around is not recovering";
  EXPECT_EQ(planner::status_of(ExplorationPhase::confirming_finish), ExplorationStatus::exploring);
  EXPECT_EQ(planner::status_of(ExplorationPhase::recovery_backing), ExplorationStatus::recovering);
  EXPECT_EQ(planner::status_of(ExplorationPhase::recovery_turning), ExplorationStatus::recovering);
  EXPECT_EQ(planner::status_of(ExplorationPhase::returning), ExplorationStatus::returning);
  EXPECT_EQ(planner::status_of(ExplorationPhase::finished), ExplorationStatus::finished);
  EXPECT_EQ(planner::status_of(ExplorationPhase::stuck), ExplorationStatus::stuck);
}

TEST(ExplorationController, WithoutAnInitialTurnTheFirstTickPlans) {
  Loop loop(hall(), kWestEnd);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  loop.tick();
  EXPECT_TRUE(loop.step.replanned);
  ASSERT_TRUE(loop.controller.goal().has_value());
  EXPECT_GT(loop.controller.goal()->x, 3.0) << "the frontier where the laser's range ends, towards the east end";
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::exploring);
}

TEST(ExplorationController, AnInitialTurnComesBeforeTheFirstPlan) {
  planner::ExplorationConfig config;
  config.initial_turn = true;
  Loop loop(hall(), kWestEnd, config);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::initial_turn);
  bool planned_while_turning = false;
  const double turned = turned_until(
      loop,
      [&] {
    if (loop.controller.phase() != ExplorationPhase::initial_turn) return true;
    planned_while_turning |= loop.step.replanned || loop.controller.goal().has_value() || !loop.controller.path().points.empty();
    return false;
      },
      20.0);
  EXPECT_FALSE(planned_while_turning);
  ASSERT_EQ(loop.controller.phase(), ExplorationPhase::exploring) << names(loop.phases);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::exploring) << "a look around, not a recovery";
  EXPECT_GE(turned, kTurn - 1e-9) << "a full circle";
  EXPECT_LT(turned, kTurn + 0.3);
  EXPECT_LT(distance(loop.robot.pose(), kWestEnd), 1e-9) << "on the spot";
  EXPECT_TRUE(loop.step.replanned) << "the first plan in the tick the turn ends";
  EXPECT_TRUE(loop.controller.goal().has_value());
  EXPECT_EQ(loop.recoveries_started, 0);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 0) << "not counted as a recovery";
  EXPECT_EQ(names(loop.phases), "initial_turn exploring");
}

TEST(ExplorationController, ABumpBacksOffThenTurnsThenExploresAgainAndProgressClearsTheCount) {
  Loop loop(u_hall(), kWestEnd);
  loop.run_until([] { return false; }, 3.0);
  ASSERT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  ASSERT_GT(loop.robot.pose().x_m, kWestEnd.x_m + 0.1) << "driving east";
  const robot::Pose2 at_bump = loop.robot.pose();

  loop.robot.bump();
  loop.tick();
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::recovery_backing);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::recovering);
  EXPECT_TRUE(loop.step.recovery_started);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 1);
  const double backing_from = loop.t();

  ASSERT_TRUE(loop.run_until_phase_is_not(ExplorationPhase::recovery_backing, 5.0));
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::recovery_turning);
  EXPECT_NEAR(loop.t() - backing_from, 1.5, 0.15) << "recovery_backoff_s";
  const robot::Pose2 backed = loop.robot.pose();
  EXPECT_LT(backed.x_m, at_bump.x_m - 0.03) << "reversed, away from what it hit";

  const double turned = turned_until(
      loop, [&] { return loop.controller.phase() != ExplorationPhase::recovery_turning; }, 10.0);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring) << names(loop.phases);
  EXPECT_GE(turned, kTurn - 0.05);
  EXPECT_LT(distance(loop.robot.pose(), backed), 0.02) << "turning on the spot";
  EXPECT_TRUE(loop.step.replanned) << "a replan as soon as the recovery ends";
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 1) << "no progress yet";

  ASSERT_TRUE(loop.run_until([&] { return loop.controller.recoveries_in_a_row() == 0; }, 15.0)) << "progress resumes";
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  EXPECT_EQ(names(loop.phases), "exploring recovery_backing recovery_turning exploring");
  EXPECT_EQ(loop.recoveries_started, 1);
}

TEST(ExplorationController, ABumpDuringARecoveryStartsNoOtherRecovery) {
  Loop loop(hall(), kWestEnd);
  loop.run_until([] { return false; }, 3.0);
  loop.robot.bump();
  loop.tick();
  ASSERT_EQ(loop.controller.phase(), ExplorationPhase::recovery_backing);
  loop.run_until([] { return false; }, 0.5);
  loop.robot.bump();
  loop.tick();
  loop.run_until_phase_is_not(ExplorationPhase::recovery_backing, 5.0);
  loop.run_until([] { return false; }, 0.5);
  loop.robot.bump();
  ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::exploring, 10.0));
  EXPECT_EQ(loop.recoveries_started, 1);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 1);
  loop.run_until([] { return false; }, 1.0);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring) << "the bumps felt while recovering are not replayed";
}

TEST(ExplorationController, WithAWallBehindARecoveryTurnsWithoutBackingOff) {
  // 0.25 m from the west wall: 0.145 m behind the robot's edge, less than the 0.2 m a back-off needs.
  const robot::Pose2 start{0.3, 0.75, 0.0};
  Loop loop(hall(), start);
  loop.tick();
  loop.robot.bump();
  loop.tick();
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::recovery_turning);
  EXPECT_TRUE(loop.step.recovery_started);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 1);
  ASSERT_TRUE(loop.run_until_phase_is_not(ExplorationPhase::recovery_turning, 10.0));
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  EXPECT_GE(loop.robot.pose().x_m, start.x_m - 1e-3) << "it did not reverse";
  EXPECT_EQ(names(loop.phases), "exploring recovery_turning exploring");
}

TEST(ExplorationController, AStallOfStallTimeoutStartsARecoveryNotBefore) {
  Loop loop(u_hall(), kWestEnd);
  loop.robot.hold(true);  // the wheels turn, the robot goes nowhere
  ASSERT_TRUE(loop.run_until_phase_is_not(ExplorationPhase::exploring, 20.0));
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::recovery_backing);
  EXPECT_GT(loop.t(), loop.controller.config().stall_timeout_s - 1e-6) << "not before stall_timeout_s without motion";
  EXPECT_LT(loop.t(), loop.controller.config().stall_timeout_s + 0.25);
  EXPECT_TRUE(loop.step.recovery_started);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), 1);
  loop.robot.hold(false);
  ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::exploring, 10.0));
  ASSERT_TRUE(loop.run_until([&] { return loop.controller.recoveries_in_a_row() == 0; }, 15.0)) << "progress once free";
  EXPECT_EQ(names(loop.phases), "exploring recovery_backing recovery_turning exploring");
}

/// Held in place (it can turn, not drive), the robot makes no progress: max_recoveries recoveries run, and
/// the next stall or bump is the stuck one: not one earlier, not one later. By stalls, the goal is given up
/// on from the second recovery on, and the next goal chosen must not count as progress.
class StuckAfterMaxRecoveries : public testing::TestWithParam<int> {};

TEST_P(StuckAfterMaxRecoveries, ByStalls) {
  planner::ExplorationConfig config;
  config.max_recoveries = GetParam();
  config.max_blacklist_resets = 100;  // the one frontier, blacklisted after each recovery, is always tried again
  Loop loop(hall(), kWestEnd, config);
  loop.robot.hold(true);
  const double cycle_s = config.stall_timeout_s + config.recovery_backoff_s + kTurn / config.recovery_turn_radps + 2.0;
  ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::stuck, cycle_s * (config.max_recoveries + 2))) << names(loop.phases);
  std::string expected = "exploring";
  for (int i = 0; i < config.max_recoveries; ++i) expected += " recovery_backing recovery_turning exploring";
  EXPECT_EQ(names(loop.phases), expected + " stuck");
  EXPECT_EQ(loop.recoveries_started, config.max_recoveries);
  EXPECT_EQ(loop.controller.recoveries_in_a_row(), config.max_recoveries + 1);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::stuck);
  // Final: freed and bumped, it stays stuck and stops.
  loop.robot.hold(false);
  loop.robot.bump();
  loop.run_until([] { return false; }, 3.0);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::stuck);
  EXPECT_EQ(loop.step.command.linear_mps, 0.0);
  EXPECT_EQ(loop.step.command.angular_radps, 0.0);
}

TEST_P(StuckAfterMaxRecoveries, ByBumps) {
  planner::ExplorationConfig config;
  config.max_recoveries = GetParam();
  config.max_blacklist_resets = 100;
  Loop loop(hall(), kWestEnd, config);
  loop.robot.hold(true);
  loop.tick();
  int bumps = 0;
  for (; bumps <= config.max_recoveries + 1 && loop.controller.phase() != ExplorationPhase::stuck; ++bumps) {
    ASSERT_EQ(loop.controller.phase(), ExplorationPhase::exploring) << "after " << bumps << " bumps: " << names(loop.phases);
    loop.robot.bump();
    loop.tick();
    if (loop.controller.phase() != ExplorationPhase::stuck) {
      ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::exploring, 15.0));
    }
  }
  EXPECT_EQ(bumps, config.max_recoveries + 1) << "the bump past max_recoveries is the stuck one";
  std::string expected = "exploring";
  for (int i = 0; i < config.max_recoveries; ++i) expected += " recovery_backing recovery_turning exploring";
  EXPECT_EQ(names(loop.phases), expected + " stuck");
  EXPECT_EQ(loop.step.command.linear_mps, 0.0) << "stopped in the tick it gave up";
}

INSTANTIATE_TEST_SUITE_P(MaxRecoveries, StuckAfterMaxRecoveries, testing::Values(1, 2, 6));

TEST(ExplorationController, AGoalWithoutProgressForProgressTimeoutIsBlacklisted) {
  planner::ExplorationConfig config;
  config.stall_timeout_s = 1000.0;  // no stall recovery: only the progress timeout acts
  Loop loop(long_hall(), {5.0, 0.75, 0.0}, config);
  loop.robot.freeze(true);
  loop.tick();
  ASSERT_TRUE(loop.controller.goal().has_value());
  const planner::Point2 first = *loop.controller.goal();
  ASSERT_GT(std::abs(first.x - 5.0), 2.0) << "one of the two ends";
  ASSERT_TRUE(loop.run_until([&] { return loop.step.goal_blacklisted; }, config.progress_timeout + 5.0));
  EXPECT_GT(loop.t(), config.progress_timeout) << "not before progress_timeout";
  EXPECT_LT(loop.t(), config.progress_timeout + 0.5);
  EXPECT_EQ(loop.goal_changes, 2) << "the first goal kept until then, then the other";
  EXPECT_TRUE(loop.step.goal_changed);
  ASSERT_TRUE(loop.controller.goal().has_value());
  const planner::Point2 second = *loop.controller.goal();
  EXPECT_GT(std::hypot(second.x - first.x, second.y - first.y), config.blacklist_radius_m);
  EXPECT_LT((second.x - 5.0) * (first.x - 5.0), 0.0) << "the other end of the hall";
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
  EXPECT_EQ(loop.recoveries_started, 0);
}

/// A bonus for the frontiers on one side of x: which side the test chooses.
struct SideBonus final : planner::FrontierBonus {
  bool east = true;
  double bonus(const planner::Frontier& f, const planner::OccupancyGrid&, const robot::Pose2& robot_pose) const override {
    return (f.centroid.x > robot_pose.x_m) == east ? 100.0 : 0.0;
  }
};

/// A robot turned between two goals (here by a bonus that moves from one end of the hall to the other every
/// 5 s; in a trial, by frontiers that flicker) makes progress towards neither: each goal takes up its own
/// progress clock again when chosen again, and one is blacklisted once progress_timeout has passed.
TEST(ExplorationController, GoalsSwitchedBetweenWithoutProgressStillTimeOut) {
  planner::ExplorationConfig config;
  config.stall_timeout_s = 1000.0;  // no stall recovery: only the progress timeout acts
  Loop loop(long_hall(), {5.0, 0.75, 0.0}, config);
  SideBonus bonus;
  loop.controller.set_bonus(&bonus);
  loop.robot.freeze(true);
  const bool blacklisted = loop.run_until(
      [&] {
    bonus.east = int(loop.t() / 5.0) % 2 == 0;
    return loop.step.goal_blacklisted;
      },
      3 * config.progress_timeout);
  EXPECT_TRUE(blacklisted);
  EXPECT_GT(loop.t(), config.progress_timeout) << "not before progress_timeout";
  EXPECT_LT(loop.t(), config.progress_timeout + 6.0) << "the first goal's clock ran on while the other was chosen";
  EXPECT_GE(loop.goal_changes, 6) << "the goal switched every 5 s";
}

/// In a straight hall longer than the laser's range the frontier recedes as fast as the robot drives, so the
/// path to its goal never shortens; yet the robot maps all the way, and such a goal is not given up on.
TEST(ExplorationController, AGoalWhoseFrontierRecedesAsTheRobotMapsIsNotBlacklisted) {
  planner::ExplorationConfig config;
  Loop loop(test::walled_room(300, 30), kWestEnd, config);  // 15 m long
  int blacklisted = 0;
  const bool far = loop.run_until(
      [&] {
    blacklisted += loop.step.goal_blacklisted;
    return loop.robot.pose().x_m > 10.0;
      },
      4 * config.progress_timeout);
  EXPECT_TRUE(far) << "only at x " << loop.robot.pose().x_m << " after " << loop.t() << " s";
  EXPECT_GT(loop.t(), 2 * config.progress_timeout) << "driven for over two progress timeouts";
  EXPECT_EQ(blacklisted, 0);
  EXPECT_EQ(loop.recoveries_started, 0);
}

/// The goal's frontier missing from a replan (a frontier near min_frontier_size flickers with the laser's
/// noise) keeps the goal, unreached, for goal_missing_replans replans; the next replan without it gives it up.
/// Here the robot's first scan sees all of a 3.5 x 1.5 m room but the shadow of a pillar; driving towards
/// it, the robot sees behind the pillar before it gets there, and the frontier is gone for good.
class GoalKeptWhileItsFrontierIsMissing : public testing::TestWithParam<int> {};

TEST_P(GoalKeptWhileItsFrontierIsMissing, ForGoalMissingReplansThenTheFinishIsConfirmed) {
  std::vector<std::string> rows;
  for (int r = 0; r < 30; ++r) {
    std::string row(70, r == 0 || r == 29 ? '#' : '.');
    row.front() = row.back() = '#';
    if (r >= 12 && r < 18) std::fill(row.begin() + 30, row.begin() + 36, '#');  // the pillar, x 1.5 to 1.8
    rows.push_back(row);
  }
  planner::ExplorationConfig config;
  config.goal_missing_replans = GetParam();
  Loop loop(test::ascii_grid(rows), kWestEnd, config);
  ASSERT_TRUE(loop.run_until([&] { return loop.step.replanned && loop.controller.frontiers().empty(); }, 60.0));
  int empty_replans = 1;
  const std::optional<planner::Point2> goal = loop.controller.goal();
  while (loop.controller.phase() == ExplorationPhase::exploring && empty_replans <= config.goal_missing_replans + 2) {
    ASSERT_TRUE(goal.has_value());
    EXPECT_EQ(loop.controller.goal()->x, goal->x) << "the same goal kept";
    EXPECT_GT(distance(*goal, loop.robot.pose()), 0.5) << "and not reached";
    loop.tick();
    empty_replans += loop.step.replanned;
    ASSERT_TRUE(loop.controller.frontiers().empty());
  }
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::confirming_finish);
  EXPECT_EQ(empty_replans, config.goal_missing_replans + 1);
  EXPECT_FALSE(loop.controller.goal().has_value());
}

INSTANTIATE_TEST_SUITE_P(GoalMissingReplans, GoalKeptWhileItsFrontierIsMissing, testing::Values(0, 1, 3));

TEST(ExplorationController, ConfirmsTheFinishWithAFullTurnBeforeFinishing) {
  const robot::Pose2 start{1.0, 0.75, 0.0};
  Loop loop(small_room(), start);
  loop.tick();
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::confirming_finish) << "nothing left to explore after the first scan";
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::exploring);
  EXPECT_FALSE(loop.controller.goal().has_value());
  const double turned = turned_until(
      loop, [&] { return loop.controller.phase() != ExplorationPhase::confirming_finish; }, 20.0);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::finished) << names(loop.phases);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::finished);
  EXPECT_GE(turned, kTurn - 1e-9) << "not finished before a full look around";
  EXPECT_LT(distance(loop.robot.pose(), start), 1e-9);
  EXPECT_EQ(loop.recoveries_started, 0);
  EXPECT_EQ(names(loop.phases), "confirming_finish finished");
  loop.run_until([] { return false; }, 3.0);
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::finished) << "final";
  EXPECT_EQ(loop.step.command.angular_radps, 0.0);
}

TEST(ExplorationController, AFrontierFoundWhileConfirmingTheFinishIsExplored) {
  // Two rooms, 2 m and 5.9 m long; the door between them (x 2.0 to 2.05, y 0.45 to 1.05) opens while the
  // robot looks around.
  std::vector<std::string> rows;
  for (int r = 0; r < 30; ++r) {
    std::string row(160, r == 0 || r == 29 ? '#' : '.');
    row.front() = row.back() = '#';
    row[40] = '#';
    rows.push_back(row);
  }
  const robot::Pose2 start{1.0, 0.75, 0.0};
  Loop loop(test::ascii_grid(rows), start);
  loop.tick();
  ASSERT_EQ(loop.controller.phase(), ExplorationPhase::confirming_finish);
  loop.run_until([] { return false; }, 1.0);
  for (int y = 9; y < 21; ++y) loop.robot.world().at({40, y}) = planner::OccupancyGrid::free;
  ASSERT_TRUE(loop.run_until_phase_is_not(ExplorationPhase::confirming_finish, 20.0));
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring) << names(loop.phases);
  ASSERT_TRUE(loop.controller.goal().has_value());
  EXPECT_GT(loop.controller.goal()->x, 2.0) << "beyond the door";
  ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::finished, 300.0)) << names(loop.phases);
  EXPECT_GT(loop.robot.pose().x_m, 2.0) << "it went through";
  EXPECT_EQ(loop.phases.at(loop.phases.size() - 2), ExplorationPhase::confirming_finish) << "and looked around again before finishing";
}

TEST(ExplorationController, ReturnsToTheStartWhenAskedThenFinishes) {
  planner::ExplorationConfig config;
  config.return_to_start = true;
  Loop loop(hall(), kWestEnd, config);
  double furthest = 0.0;
  std::optional<planner::Point2> return_goal;
  ASSERT_TRUE(loop.run_until(
      [&] {
    furthest = std::max(furthest, loop.robot.pose().x_m);
    if (loop.controller.phase() == ExplorationPhase::returning && !return_goal) return_goal = loop.controller.goal();
    return loop.controller.phase() == ExplorationPhase::finished;
      },
      300.0))
      << names(loop.phases);
  EXPECT_EQ(names(loop.phases), "exploring confirming_finish returning finished");
  EXPECT_GT(furthest, 2.4) << "far enough east to see the end wall";
  ASSERT_TRUE(return_goal.has_value());
  EXPECT_LT(distance(*return_goal, kWestEnd), 0.1) << "the goal of returning is the start";
  EXPECT_LE(distance(loop.robot.pose(), kWestEnd), config.follower.goal_tolerance_m + 0.02);
  EXPECT_EQ(loop.controller.status(), ExplorationStatus::finished);
}

TEST(ExplorationController, WithoutReturnToStartItFinishesWhereItIs) {
  Loop loop(hall(), kWestEnd);
  ASSERT_TRUE(loop.run_until_phase(ExplorationPhase::finished, 300.0)) << names(loop.phases);
  EXPECT_EQ(names(loop.phases), "exploring confirming_finish finished");
  EXPECT_GT(distance(loop.robot.pose(), kWestEnd), 1.0);
}

TEST(ExplorationController, SteerCommandsFromThePlanAsItStandsAndPlanThenMapsAndReplansAsUpdateWould) {
  // A wall-clock robot's tick in two halves: steer() touches neither the map nor the plan, plan() then does
  // what update() does in one; the next tick follows the new plan.
  Loop split(hall(), kWestEnd), whole(hall(), kWestEnd);
  split.obs = split.robot.observe();
  whole.obs = whole.robot.observe();
  planner::ExplorationStep step = split.controller.steer(split.obs);
  EXPECT_FALSE(step.replanned);
  EXPECT_EQ(split.controller.map().grid().free_area_m2(), 0.0) << "steer() mapped the scan";
  EXPECT_FALSE(split.controller.goal().has_value());
  EXPECT_EQ(step.command.linear_mps, 0.0) << "no plan yet: it stands";
  EXPECT_EQ(step.command.angular_radps, 0.0);
  split.controller.plan(split.obs, step);
  EXPECT_TRUE(step.replanned);
  EXPECT_TRUE(step.goal_changed);
  const planner::ExplorationStep whole_step = whole.controller.update(whole.obs);
  EXPECT_TRUE(whole_step.replanned);
  EXPECT_GT(split.controller.map().grid().free_area_m2(), 1.0);
  EXPECT_EQ(split.controller.map().grid().cells, whole.controller.map().grid().cells);
  ASSERT_TRUE(split.controller.goal().has_value());
  ASSERT_TRUE(whole.controller.goal().has_value());
  EXPECT_EQ(split.controller.goal()->x, whole.controller.goal()->x);
  EXPECT_EQ(split.controller.goal()->y, whole.controller.goal()->y);
  // A plan() with nothing due does nothing.
  planner::ExplorationStep idle;
  split.controller.plan(split.obs, idle);
  EXPECT_FALSE(idle.replanned);
  // The next tick drives along the new plan.
  split.robot.advance(0.1);
  split.obs = split.robot.observe();
  step = split.controller.steer(split.obs);
  EXPECT_GT(step.command.linear_mps, 0.0);
}

TEST(ExplorationController, AScanSeenAgainIsNotMappedAgain) {
  // A robot whose ticks outpace its laser shows one scan to several ticks: mapped at the pose it was taken,
  // once, not again where the robot has moved since.
  planner::ExplorationConfig config;
  config.map_update_frequency = 100.0;  // every tick may map
  Loop loop(hall(), kWestEnd, config);
  loop.tick();
  const std::vector<std::int8_t> mapped = loop.controller.map().grid().cells;
  robot::Observation again = loop.robot.observe();
  again.stamp_s += 0.5;
  again.odom_pose.x_m += 1.0;  // moved on, the laser has not turned since
  again.scan = loop.obs.scan;
  again.scan_pose.reset();
  loop.controller.update(again);
  EXPECT_EQ(loop.controller.map().grid().cells, mapped);
  // A new scan there is mapped.
  again.stamp_s += 0.1;
  again.scan.stamp_s = again.stamp_s;
  loop.controller.update(again);
  EXPECT_NE(loop.controller.map().grid().cells, mapped);
}

// --- with a navigator (Nav2): the controller chooses, the navigator drives ------------------------------

namespace {
/// The loop with the robot's navigator driving: the controller's command is never sent; a test tells the
/// controller what the navigator said of the current goal before the next tick.
struct NavigatorLoop : Loop {
  explicit NavigatorLoop(planner::OccupancyGrid world, robot::Pose2 start, planner::ExplorationConfig config = {}) : Loop(std::move(world), start) {
    controller = planner::ExplorationController(config, robot.limits(), planner::GoalDriver::navigator);
  }
  void tick_with(robot::GoalState state, std::optional<double> distance_m = std::nullopt, int recoveries = 0) {
    controller.on_navigation({1, state, distance_m, recoveries});
    tick();
  }
};
}  // namespace

TEST(ExplorationControllerWithNavigator, AnAbortedGoalIsBlacklistedAndAnotherChosenAtOnce) {
  NavigatorLoop loop(long_hall(), {5.0, 0.75, 0.0});
  loop.tick();
  ASSERT_TRUE(loop.controller.goal().has_value());
  const planner::Point2 first = *loop.controller.goal();
  loop.tick_with(robot::GoalState::active, 4.0);
  EXPECT_FALSE(loop.step.goal_blacklisted);
  loop.tick_with(robot::GoalState::aborted);
  EXPECT_TRUE(loop.step.goal_blacklisted);
  EXPECT_TRUE(loop.step.goal_changed);
  ASSERT_TRUE(loop.controller.goal().has_value());
  EXPECT_LT((loop.controller.goal()->x - 5.0) * (first.x - 5.0), 0.0) << "the other end of the hall";
  EXPECT_EQ(loop.step.command.linear_mps, 0.0);
  EXPECT_EQ(loop.step.command.angular_radps, 0.0);
}

TEST(ExplorationControllerWithNavigator, ARejectedGoalIsBlacklistedToo) {
  NavigatorLoop loop(long_hall(), {5.0, 0.75, 0.0});
  loop.tick();
  loop.tick_with(robot::GoalState::rejected);
  EXPECT_TRUE(loop.step.goal_blacklisted);
}

TEST(ExplorationControllerWithNavigator, SucceededIsTheGoalReached) {
  NavigatorLoop loop(long_hall(), {5.0, 0.75, 0.0});
  loop.tick();
  const planner::Point2 first = *loop.controller.goal();
  loop.tick_with(robot::GoalState::succeeded);
  EXPECT_FALSE(loop.step.goal_blacklisted) << "reached, not failed";
  EXPECT_TRUE(loop.step.replanned);
  ASSERT_TRUE(loop.controller.goal().has_value());
  EXPECT_LT((loop.controller.goal()->x - 5.0) * (first.x - 5.0), 0.0) << "the goal reached is done with";
}

TEST(ExplorationControllerWithNavigator, TheFeedbacksDistanceIsTheProgress) {
  planner::ExplorationConfig config;
  NavigatorLoop loop(long_hall(), {5.0, 0.75, 0.0}, config);
  loop.robot.freeze(true);  // the robot stands: only the feedback can show progress
  loop.tick();
  double d = 4.0;
  // The navigator getting closer, 0.2 m a second, for longer than progress_timeout: no blacklisting.
  for (int i = 0; i < 10 * int(config.progress_timeout + 10); ++i) {
    if (i % 10 == 0) d -= 0.2;
    loop.tick_with(robot::GoalState::active, d);
    ASSERT_FALSE(loop.step.goal_blacklisted) << "at " << loop.t() << " s, " << d << " m left";
  }
  // Then no closer: blacklisted once progress_timeout has passed since the last step closer (at most 1 s
  // before this), not before.
  const double stalled_at = loop.t();
  ASSERT_TRUE(loop.run_until(
      [&] {
    loop.controller.on_navigation({1, robot::GoalState::active, d, 3});
    return loop.step.goal_blacklisted;
      },
      config.progress_timeout + 5.0));
  EXPECT_GT(loop.t() - stalled_at, config.progress_timeout - 1.0);
  EXPECT_LT(loop.t() - stalled_at, config.progress_timeout + 0.5);
}

TEST(ExplorationControllerWithNavigator, ABumpStartsNoRecoveryAndNoCommandIsGiven) {
  NavigatorLoop loop(long_hall(), {5.0, 0.75, 0.0});
  loop.tick();
  loop.robot.bump();
  for (int i = 0; i < 20; ++i) {
    loop.tick_with(robot::GoalState::active, 4.0);
    EXPECT_EQ(loop.step.command.linear_mps, 0.0);
    EXPECT_EQ(loop.step.command.angular_radps, 0.0);
  }
  EXPECT_EQ(loop.recoveries_started, 0) << "the navigator recovers on its own";
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::exploring);
}

TEST(ExplorationControllerWithNavigator, WithNothingLeftItFinishesWithoutTheLookAroundTurn) {
  NavigatorLoop loop(small_room(), {1.0, 0.75, 0.0});
  loop.tick();
  EXPECT_EQ(loop.controller.phase(), ExplorationPhase::finished) << "a turn on the spot is not a goal";
}

TEST(ExplorationControllerWithNavigator, AnInitialTurnIsRefused) {
  planner::ExplorationConfig config;
  config.initial_turn = true;
  try {
    planner::ExplorationController controller(config, robot::MotionLimits{}, planner::GoalDriver::navigator);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "exploration.initial_turn: a turn on the spot is a velocity command; with a navigator (robot.drive nav2) the navigator drives");
  }
}
