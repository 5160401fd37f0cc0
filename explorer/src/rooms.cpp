#include "vemx/explorer/rooms.hpp"

namespace vemx::explorer {

RoomTracker::RoomTracker(std::vector<RoomInfo> rooms, RoomRuleConfig config) : rooms_(std::move(rooms)), config_(config) {}

const RoomInfo* RoomTracker::room_at(planner::Point2 p) const {
  for (const RoomInfo& room : rooms_)
    if (robot::point_in_polygon(p, room.polygon)) return &room;
  return nullptr;
}

RoomVisit* RoomTracker::visit_of(const std::string& id) {
  for (RoomVisit& v : visits_)
    if (v.id == id) return &v;
  return nullptr;
}

RoomTracker::Change RoomTracker::update(double t_s, double dt_s, planner::Point2 p) {
  Change change;
  const RoomInfo* now = room_at(p);
  const int index = now ? int(now - rooms_.data()) : -1;
  if (current_ >= 0) visit_of(rooms_[std::size_t(current_)].id)->time_inside_s += dt_s;
  if (index != current_) {
    if (current_ >= 0) change.left = rooms_[std::size_t(current_)].id;
    current_ = index;
    current_since_s_ = t_s;
    if (now) {
      change.entered = now->id;
      if (!visit_of(now->id)) visits_.push_back({now->id, now->kind, now->anomalous, t_s, std::nullopt, 0.0});
    }
  }
  if (current_ >= 0) {
    RoomVisit* visit = visit_of(rooms_[std::size_t(current_)].id);
    if (!visit->explored_s && t_s - current_since_s_ >= config_.dwell_s - 1e-9) {
      visit->explored_s = t_s;
      change.explored = visit->id;
    }
  }
  return change;
}

int RoomTracker::explored_count() const {
  int n = 0;
  for (const RoomVisit& v : visits_) n += v.explored_s.has_value();
  return n;
}

int RoomTracker::anomalous_explored_count() const {
  int n = 0;
  for (const RoomVisit& v : visits_) n += v.explored_s.has_value() && v.anomalous;
  return n;
}

}  // namespace vemx::explorer
