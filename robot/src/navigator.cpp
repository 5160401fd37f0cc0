#include "vemx/robot/navigator.hpp"

namespace vemx::robot {

const char* to_string(GoalState state) {
  switch (state) {
    case GoalState::none:
      return "none";
    case GoalState::sent:
      return "sent";
    case GoalState::active:
      return "active";
    case GoalState::succeeded:
      return "succeeded";
    case GoalState::canceled:
      return "canceled";
    case GoalState::aborted:
      return "aborted";
    case GoalState::rejected:
      return "rejected";
  }
  return "none";
}

bool is_final(GoalState state) {
  return state == GoalState::succeeded || state == GoalState::canceled || state == GoalState::aborted || state == GoalState::rejected;
}

}  // namespace vemx::robot
