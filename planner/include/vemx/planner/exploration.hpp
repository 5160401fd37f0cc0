#pragma once
// Frontier exploration as a closed loop: map every scan, replan at planner_frequency (frontier search,
// then A* to the chosen frontier), follow the path, recover when stuck, blacklist goals that make no
// progress, and finish when no reachable frontier is left (optionally back at the start).

#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/costmap.hpp"
#include "vemx/planner/follower.hpp"
#include "vemx/planner/frontier.hpp"
#include "vemx/planner/occupancy_map.hpp"
#include "vemx/planner/path_search.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::planner {

/// Every planner tunable; explore_lite's names and defaults where it has them.
struct ExplorationConfig {
  double planner_frequency = 1.0;       ///< Hz, explore_lite's default
  double map_update_frequency = 5.0;    ///< Hz: scans inserted into the map (the LDS-01 turns at 5 Hz)
  double progress_timeout = 30.0;       ///< s without getting closer to the goal before it is blacklisted (explore_lite)
  double progress_epsilon_m = 0.1;      ///< getting this much closer to the goal, along the planned path, counts as progress
  double progress_area_m2 = 1.0;        ///< so does mapping this much more area (a frontier receding as the robot nears it)
  double blacklist_radius_m = 0.5;      ///< frontiers whose goal lies this close to a failed goal are skipped
  double blacklist_duration_s = 120.0;  ///< then they may be tried again
  double goal_hysteresis = 1.0;         ///< keep the current goal unless another frontier is cheaper by this much
  double goal_match_radius_m = 1.0;     ///< a frontier passing this close to the current goal is still its frontier
  int goal_missing_replans = 3;         ///< replans the goal is kept while its frontier is missing (a flickering frontier)
  bool return_to_start = false;         ///< drive back to the start pose once everything is explored
  bool initial_turn = false;            ///< turn a full circle before the first plan (a curious robot looks before it chooses)
  double stall_timeout_s = 8.0;         ///< no motion (or blocked) this long while following a path: recover
  double stall_distance_m = 0.05;
  int max_recoveries = 6;           ///< recoveries in a row without progress before giving up as stuck
  int max_blacklist_resets = 3;     ///< when only blacklisted frontiers are left, clear the list this often before finishing
  double recovery_backoff_s = 1.5;  ///< reverse this long (if the way behind is clear), then turn a full circle
  double recovery_backoff_mps = 0.06;
  double recovery_turn_radps = 1.5;
  MapConfig map;
  CostmapConfig costmap;
  FrontierConfig frontier;
  FollowerConfig follower;

  /// The settable fields (DESIGN.md §5), each under "exploration." in a trial's settings. Cross-field rules
  /// are in validate().
  static constexpr auto fields() {
    using S = ExplorationConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("planner_frequency", &S::planner_frequency, "Hz", open_closed(0, 100), "replans per second"),
        number("map_update_frequency", &S::map_update_frequency, "Hz", open_closed(0, 1000), "scans inserted into the map per second"),
        number("progress_timeout", &S::progress_timeout, "s", positive(), "without progress this long a goal is blacklisted"),
        number("progress_epsilon_m", &S::progress_epsilon_m, "m", positive(), "getting this much closer counts as progress"),
        number("progress_area_m2", &S::progress_area_m2, "m2", positive(), "mapping this much more area counts as progress"),
        number("blacklist_radius_m", &S::blacklist_radius_m, "m", non_negative(), "frontiers this close to a failed goal are skipped"),
        number("blacklist_duration_s", &S::blacklist_duration_s, "s", positive(), "how long a failed goal stays blacklisted"),
        number("goal_hysteresis", &S::goal_hysteresis, "", non_negative(), "another frontier must be this much cheaper to replace the goal"),
        number("goal_match_radius_m", &S::goal_match_radius_m, "m", non_negative(), "a frontier this close to the goal is still its frontier"),
        number("goal_missing_replans", &S::goal_missing_replans, "", at_least(0), "replans the goal is kept while its frontier is missing"),
        flag("return_to_start", &S::return_to_start, "drive back to the start once everything is explored"),
        flag("initial_turn", &S::initial_turn, "turn a full circle before the first plan"),
        number("stall_timeout_s", &S::stall_timeout_s, "s", positive(), "no motion this long while following a path: recover"),
        number("stall_distance_m", &S::stall_distance_m, "m", non_negative().finite_only(), "moving less than this counts as no motion"),
        number("max_recoveries", &S::max_recoveries, "", at_least(1), "recoveries in a row without progress before stuck"),
        number("max_blacklist_resets", &S::max_blacklist_resets, "", at_least(0), "times the blacklist is cleared before finishing"),
        number("recovery_backoff_s", &S::recovery_backoff_s, "s", non_negative().finite_only(), "how long a recovery reverses"),
        number("recovery_backoff_mps", &S::recovery_backoff_mps, "m/s", non_negative().finite_only(), "reversing speed of a recovery"),
        number("recovery_turn_radps", &S::recovery_turn_radps, "rad/s", positive().finite_only(), "turn rate of a recovery's full circle"),
        section("map", &S::map, "the occupancy map"),
        section("costmap", &S::costmap, "traversal costs"),
        section("frontier", &S::frontier, "frontier search and cost"),
        section("follower", &S::follower, "the pure-pursuit follower"),
    };
  }
};

/// Validates a configuration: every field's range (ExplorationConfig::fields()) and the cross-field rules;
/// throws std::invalid_argument naming the field as a trial setting ("exploration.planner_frequency: ...").
void validate(const ExplorationConfig& config);

/// The coarse status, which ends a trial when finished or stuck.
enum class ExplorationStatus { exploring, recovering, returning, finished, stuck };
const char* to_string(ExplorationStatus status);

/// What the controller is doing: its sub-states, each a named behaviour (as Nav2's behaviour tree names its
/// recoveries). The transitions:
///   initial_turn      -> exploring          a full turn done (exploration.initial_turn; the first plan follows at once)
///   exploring         -> recovery_backing   a bump, or no motion for stall_timeout_s along a path, with room behind
///                     -> recovery_turning   the same without room behind
///                     -> confirming_finish  no reachable frontier left (none that is not blacklisted, the list cleared
///                                           max_blacklist_resets times)
///                     -> returning/finished the same, when the look-around was made already (finish_looked_around_)
///                     -> stuck              a bump or stall that would be recovery max_recoveries + 1 without progress
///   recovery_backing  -> recovery_turning   recovery_backoff_s reversed, or the way behind closed
///   recovery_turning  -> exploring          a full turn done (then a replan at once)
///   confirming_finish -> exploring          a full turn done; the replan that follows at once finds a goal, or goes on to
///                     -> returning          no goal, return_to_start and away from the start
///                     -> finished           no goal otherwise
///   returning         -> finished           the start reached
///                     -> recovery_*, stuck  a bump or stall, as from exploring (the replan after the recovery returns again)
/// finished and stuck are final. A bump during a turn (initial, recovery or confirming) starts no new recovery.
enum class ExplorationPhase {
  initial_turn,       ///< looking around on the spot before the first plan
  exploring,          ///< planning and following a path to the chosen frontier
  recovery_backing,   ///< recovery, first behaviour: reverse for recovery_backoff_s where the laser shows room behind
  recovery_turning,   ///< recovery, second behaviour: turn a full circle on the spot
  confirming_finish,  ///< no frontier left: a full turn on the spot to map what the last scans missed, before finishing
  returning,          ///< driving back to the start pose (return_to_start)
  finished,           ///< everything reachable explored (and back at the start when asked)
  stuck,              ///< a bump or stall after max_recoveries recoveries in a row without progress
};
const char* to_string(ExplorationPhase phase);
/// A phase's coarse status: the recoveries are `recovering`; the look-around turns (initial_turn,
/// confirming_finish) are part of `exploring`.
ExplorationStatus status_of(ExplorationPhase phase);

/// What happened during one update, for observers and reports.
struct ExplorationStep {
  robot::Twist command;
  bool replanned = false;
  bool goal_changed = false;
  bool goal_blacklisted = false;
  bool recovery_started = false;  ///< a recovery (recovery_backing or recovery_turning) began this tick
};

/// Who drives to the chosen goals: vemx's own path follower and recoveries (velocity commands), or the
/// robot's navigator (Nav2's NavigateToPose), which plans, drives and recovers on its own.
enum class GoalDriver { follower, navigator };

class ExplorationController {
 public:
  /// Throws vemx::InvalidArgument for a bad config, and for exploration.initial_turn with a navigator (the
  /// turn is a velocity command, which a navigator's robot does not take).
  ExplorationController(ExplorationConfig config, robot::MotionLimits limits, GoalDriver driver = GoalDriver::follower);

  /// One control tick: insert the scan, replan when due, and return the command to send (lockstep: the
  /// command follows this tick's map and plan).
  ExplorationStep update(const robot::Observation& observation);
  /// The same tick in two halves, for a robot that does not wait (wall clock): steer() returns the command
  /// from the plan as it stands, at once; plan() then inserts the scan and replans where steer() found it
  /// due, adding to the step what the replan did. The next tick follows the new plan: the command is never
  /// held up by the map or the planner, as Nav2's controller never waits for its planner.
  ExplorationStep steer(const robot::Observation& observation);
  void plan(const robot::Observation& observation, ExplorationStep& step);
  void set_bonus(const FrontierBonus* bonus) { bonus_ = bonus; }
  /// With GoalDriver::navigator, before a tick: the navigator's latest word on the current goal. Its
  /// feedback's distance remaining measures progress (progress_timeout); succeeded is the goal reached;
  /// aborted or rejected blacklists the goal, as an unreachable one; a goal cancelled by someone else is
  /// left, and another chosen.
  void on_navigation(const robot::GoalProgress& progress) { navigation_ = progress; }
  GoalDriver driver() const { return driver_; }
  /// After a pause from outside the trial: the time paused is no goal's failure, so the goal's progress and
  /// the stall measure start again from here, and a replan follows at once.
  void resume(const robot::Observation& observation);

  ExplorationStatus status() const { return status_of(phase_); }
  ExplorationPhase phase() const { return phase_; }
  /// Recoveries since the last progress towards a goal (or a goal reached); one more than max_recoveries is stuck.
  int recoveries_in_a_row() const { return recoveries_in_a_row_; }
  const OccupancyMap& map() const { return map_; }
  /// The map explored on: the robot's own (Observation::map), once one has come, else the scans mapped here.
  const OccupancyGrid& map_grid() const { return external_map_ ? *external_map_ : map_.grid(); }
  /// The grid of the last replan.
  const OccupancyGrid& grid() const { return grid_; }
  const std::vector<Frontier>& frontiers() const { return frontiers_; }
  std::optional<Point2> goal() const { return goal_; }
  const Path& path() const { return follower_.path(); }
  const ExplorationConfig& config() const { return config_; }

 private:
  ExplorationStep control(const robot::Observation& obs, bool defer_planning);
  void replan(const robot::Observation& obs, ExplorationStep& step);
  /// replan(), or, within steer(), marked due for plan().
  void replan_or_defer(const robot::Observation& obs, ExplorationStep& step);
  bool choose_goal(const robot::Observation& obs, const Costmap& costmap, const DistanceField& from_robot, ExplorationStep& step);
  void blacklist_goal(double now_s, ExplorationStep& step);
  /// Recovery from a bump or stall: back off if there is room, then turn a full circle. Counted towards stuck.
  void start_recovery(const robot::Observation& obs, ExplorationStep& step);
  /// Enters one of the turning phases (initial_turn, recovery_backing, recovery_turning, confirming_finish).
  void start_turn(const robot::Observation& obs, ExplorationPhase phase);
  bool turning() const;
  /// The command of a turning phase; once the full circle is done, exploring again (and a replan due).
  robot::Twist turn_command(const robot::Observation& obs, double dt_s);
  /// turn_command, and the replan at once when the turn has just ended.
  robot::Twist continue_turn(const robot::Observation& obs, double dt_s, ExplorationStep& step);
  void set_phase(ExplorationPhase phase, double now_s);
  void set_goal(Point2 goal, double now_s, ExplorationStep& step);

  /// The navigator's word, consumed by the tick (navigator only): whether the goal was reached, and the
  /// distance its feedback last gave.
  bool take_navigation(double now_s, ExplorationStep& step);

  ExplorationConfig config_;
  robot::MotionLimits limits_;
  GoalDriver driver_;
  std::optional<robot::GoalProgress> navigation_;
  std::optional<double> navigator_distance_m_;  ///< the current goal's distance remaining, from the navigator
  OccupancyMap map_;
  std::optional<OccupancyGrid> external_map_;              ///< the robot's latest map, converted
  std::shared_ptr<const robot::MapGrid> external_source_;  ///< what external_map_ was converted from
  OccupancyGrid grid_;
  std::vector<Frontier> frontiers_;
  PathFollower follower_;
  GoalBlacklist blacklist_;
  const FrontierBonus* bonus_ = nullptr;

  ExplorationPhase phase_;
  std::optional<Point2> goal_;
  std::optional<robot::Pose2> start_pose_;
  double last_replan_s_ = -1e9;
  double last_map_update_s_ = -1e9;
  std::optional<double> last_mapped_scan_s_;  ///< the stamp of the last scan inserted
  double last_stamp_s_ = 0.0;
  bool replan_now_ = true;
  // steer()'s deferred work, for plan().
  bool deferring_ = false;
  bool map_due_ = false;
  bool replan_due_ = false;

  // Progress towards the goal (explore_lite's progress_timeout).
  struct GoalProgress {
    double best_distance_m = 0.0;  ///< infinite for a goal not measured yet
    double last_progress_s = 0.0;
    double area_mark_m2 = 0.0;  ///< the map's known area when progress was last measured from
  };
  GoalProgress progress_;
  struct LeftGoal {
    Point2 goal;
    GoalProgress progress;
    double left_s;  ///< when another goal replaced it
  };
  std::vector<LeftGoal> left_goals_;  ///< goals left within the last progress_timeout, with their progress
  int goal_missing_replans_ = 0;      ///< replans in a row that found no frontier near the goal
  double known_area_m2_ = 0.0;        ///< the map's known (free or occupied) area at the last replan
  // Stall detection and recovery.
  robot::Pose2 stall_anchor_;
  double stall_anchor_s_ = 0.0;
  std::uint32_t bumps_seen_ = 0;
  int recoveries_in_a_row_ = 0;
  // The current turning phase.
  double turn_started_s_ = 0.0;
  double turned_rad_ = 0.0;
  /// confirming_finish was entered since a goal was last chosen (a goal found only by clearing the blacklist,
  /// one that failed before, keeps it): the next replan without a goal returns or finishes, with no second turn.
  bool finish_looked_around_ = false;
  int blacklist_resets_ = 0;
};

}  // namespace vemx::planner
