#pragma once
// One trial: a robot, the exploration controller (and, for the curiosity conditions, the episodic
// memory) in the closed loop of DESIGN.md, ticking at 10 Hz of robot time until the time limit, the end
// of exploration, a stop request or getting stuck.

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "vemx/explorer/events.hpp"
#include "vemx/explorer/report.hpp"
#include "vemx/explorer/rooms.hpp"
#include "vemx/planner/exploration.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::explorer {

enum class Condition { frontier, vae, lstm_inference, lstm_learning };
const char* to_string(Condition condition);
std::optional<Condition> condition_from_string(const std::string& name);

struct TrialConfig {
  std::string world = "eight_rooms";   ///< recorded in the report
  Condition condition = Condition::frontier;
  std::uint64_t seed = 0;
  double duration_s = 12.0 * 60.0;     ///< the paper's 12 minutes of robot time
  double tick_hz = 10.0;               ///< control and sensing rate
  double time_series_hz = 1.0;         ///< report time series rate
  RoomRuleConfig room_rule;
  planner::ExplorationConfig exploration;
};

/// Validates a configuration; throws std::invalid_argument naming the field.
void validate(const TrialConfig& config);

class Trial {
 public:
  /// The robot and the observers must outlive the trial.
  Trial(TrialConfig config, robot::Robot& robot, std::vector<RoomInfo> rooms);

  void add_observer(TrialObserver* observer) { observers_.push_back(observer); }
  /// Runs to the end on the calling thread and returns the report.
  TrialReport run();
  /// Asks a running trial to end at its next tick (from any thread); it ends as `stopped`, or as
  /// `interrupted` when its host is shutting down.
  enum class StopReason { none, stopped, interrupted };
  void request_stop(StopReason why = StopReason::stopped) { stop_requested_ = why; }
  const planner::ExplorationController& controller() const { return controller_; }

 private:
  void emit(int tick, double t_s, decltype(TrialEvent::body) body);

  TrialConfig config_;
  robot::Robot& robot_;
  std::vector<RoomInfo> rooms_;
  planner::ExplorationController controller_;
  std::vector<TrialObserver*> observers_;
  std::atomic<StopReason> stop_requested_{StopReason::none};
};

}  // namespace vemx::explorer
