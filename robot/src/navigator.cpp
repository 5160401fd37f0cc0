#include "vemx/robot/navigator.hpp"

namespace vemx::robot {

const char* to_string(GoalState state) {
  static constexpr const char* kNames[] = {"none", "sent", "active", "succeeded", "canceled", "aborted", "rejected"};  // GoalState's order
  return kNames[static_cast<int>(state)];
}

bool is_final(GoalState state) {
  return state == GoalState::succeeded || state == GoalState::canceled || state == GoalState::aborted || state == GoalState::rejected;
}

}  // namespace vemx::robot
