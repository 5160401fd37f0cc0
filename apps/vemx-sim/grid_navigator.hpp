#pragma once
// The emulator's Nav2 for `vemx-sim ros2 --nav2`: each NavigateToPose goal planned on the simulator's own
// grid of the world (walls and static objects, as a map server's map would have them) and driven within
// the robot's limits by vemx's path follower, with Nav2's behaviour at the edges: a goal inside an
// obstacle is moved to the nearest free cell within the planner's tolerance (NavFn's 0.5 m), the plan is
// redone once a second, no progress for a while is a recovery, and a goal without a path, or one still
// not reached after max_recoveries, is aborted.

#include "vemx/planner/costmap.hpp"
#include "vemx/planner/follower.hpp"
#include "vemx/planner/grid.hpp"
#include "vemx/planner/path_search.hpp"
#include "vemx/robot/robot.hpp"
#include "vemx/ros2_backend/emulator.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim::tools {

/// The world as an occupancy grid of `resolution` m cells over the map's bounds: occupied where a wall or a
/// static object's part lower than the robot stands (what it would bump into; actors move and are left out),
/// free where the robot could roll to from the spawn region, unknown elsewhere (outside the building).
planner::OccupancyGrid world_grid(const sim::World& world, const sim::Bounds& bounds, double resolution);

/// Nav2's values where it has them (nav2_params.yaml of turtlebot3_navigation2 and Nav2's defaults).
struct GridNavigatorConfig {
  double goal_tolerance_m = 0.25;    ///< xy_goal_tolerance
  double planner_tolerance_m = 0.5;  ///< NavFn's tolerance: how far a goal in an obstacle may be moved
  double replan_period_s = 1.0;      ///< navigate_to_pose_w_replanning_and_recovery: a new plan at 1 Hz
  double progress_radius_m = 0.5;    ///< progress checker: required_movement_radius
  double progress_time_s = 10.0;     ///< progress checker: movement_time_allowance
  int max_recoveries = 6;            ///< number_of_retries of the default behaviour tree
  /// For tests and rehearsals: the first this many goals are aborted after a second of driving, as goals
  /// are when a controller fails.
  int abort_first_goals = 0;
};

class GridNavigator final : public ros2::GoalBehaviour {
 public:
  GridNavigator(planner::OccupancyGrid world, const robot::MotionLimits& limits, GridNavigatorConfig config = {});
  void start(const robot::Pose2& goal, const robot::Observation& now) override;
  Step step(const robot::Observation& now, double dt_s) override;

 private:
  /// A new plan from the robot's cell to the goal's; false when there is none.
  bool plan(const robot::Pose2& from);
  double remaining_m(const robot::Pose2& pose) const;

  GridNavigatorConfig config_;
  planner::Costmap costmap_;
  planner::PathFollower follower_;
  robot::Pose2 goal_;
  planner::Cell goal_cell_{};
  bool goal_reachable_ = false;
  double last_plan_s_ = 0.0;
  robot::Pose2 progress_anchor_;
  double progress_anchor_s_ = 0.0;
  int recoveries_ = 0;
  int goals_started_ = 0;
  double goal_started_s_ = 0.0;
};

}  // namespace vemx::sim::tools
