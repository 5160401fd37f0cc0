#pragma once
// The rooms of the world a trial runs in, and the one rule that decides when a room counts as explored.

#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/grid.hpp"

namespace vemx::explorer {

struct RoomInfo {
  std::string id;
  std::string kind;  ///< anomaly kind: none, vegetation, static_objects, dynamic_people, ...
  bool anomalous = false;
  std::vector<planner::Point2> polygon;  ///< open ring
};

struct RoomRuleConfig {
  /// A room counts as explored once the robot's centre has stayed inside its polygon (so past its
  /// doorway, which lies on the polygon) for this long without leaving, in robot time.
  double dwell_s = 5.0;

  /// The settable fields (DESIGN.md §5), under "room_rule." in a trial's settings.
  static constexpr auto fields() {
    using namespace vemx::fields;
    return std::tuple{number("dwell_s", &RoomRuleConfig::dwell_s, "s", non_negative(), "time inside a room before it counts as explored")};
  }
};

/// Per-room bookkeeping of one trial, in the order rooms were first entered.
struct RoomVisit {
  std::string id;
  std::string kind;
  bool anomalous = false;
  double entered_s = 0.0;            ///< first entry
  std::optional<double> explored_s;  ///< when the room rule was met, if it was
  double time_inside_s = 0.0;        ///< total over all visits
};

class RoomTracker {
 public:
  struct Change {
    std::optional<std::string> left;
    std::optional<std::string> entered;
    std::optional<std::string> explored;
  };

  RoomTracker(std::vector<RoomInfo> rooms, RoomRuleConfig config);
  /// Advances to robot time `t_s` with the robot's centre at `p`; `dt_s` is the time since the last update.
  Change update(double t_s, double dt_s, planner::Point2 p);
  /// The room holding `p`, or nullptr.
  const RoomInfo* room_at(planner::Point2 p) const;
  const RoomInfo* current() const { return current_ < 0 ? nullptr : &rooms_[std::size_t(current_)]; }
  const std::vector<RoomVisit>& visits() const { return visits_; }
  const std::vector<RoomInfo>& rooms() const { return rooms_; }
  int explored_count() const;
  int anomalous_explored_count() const;

 private:
  std::vector<RoomInfo> rooms_;
  RoomRuleConfig config_;
  int current_ = -1;
  double current_since_s_ = 0.0;
  std::vector<RoomVisit> visits_;
  RoomVisit* visit_of(const std::string& id);
};

}  // namespace vemx::explorer
