#include "vemx/explorer/rooms.hpp"

#include <gtest/gtest.h>

using namespace vemx;
using explorer::RoomTracker;

namespace {

std::vector<explorer::RoomInfo> two_rooms() {
  return {{"left", "vegetation", true, {{-3, 0}, {-1, 0}, {-1, 2}, {-3, 2}}}, {"right", "none", false, {{1, 0}, {3, 0}, {3, 2}, {1, 2}}}};
}

/// Drives the tracker along a scripted path at 10 Hz: (seconds, point) legs held in place.
struct Script {
  RoomTracker tracker{two_rooms(), {}};
  double t = 0.0;
  std::vector<std::string> explored_events, entered_events, left_events;
  void hold(planner::Point2 p, double seconds) {
    for (int i = 0; i < int(std::lround(seconds * 10)); ++i) {
      const auto change = tracker.update(t, t == 0.0 ? 0.0 : 0.1, p);
      if (change.explored) explored_events.push_back(*change.explored + "@" + std::to_string(int(std::lround(t * 10))));
      if (change.entered) entered_events.push_back(*change.entered);
      if (change.left) left_events.push_back(*change.left);
      t += 0.1;
    }
  }
};

}  // namespace

TEST(RoomRule, ARoomCountsOnceTheRobotStayedInsideFiveSeconds) {
  Script s;
  s.hold({0, 1}, 2.0);   // the corridor between the rooms
  s.hold({2, 1}, 3.0);   // into the right room for 3 s: not yet explored
  s.hold({0, 1}, 1.0);   // out again
  s.hold({-2, 1}, 6.0);  // the left room for 6 s: explored 5 s after entering
  s.hold({2, 1}, 5.1);   // back to the right room for 5 s: now explored
  EXPECT_EQ(s.entered_events, (std::vector<std::string>{"right", "left", "right"}));
  EXPECT_EQ(s.left_events, (std::vector<std::string>{"right", "left"}));
  // Entered the left room at t = 6.0 s (tick 60): explored at t = 11.0 s (tick 110). The right room, entered
  // again at t = 12.0 s, at t = 17.0 s.
  EXPECT_EQ(s.explored_events, (std::vector<std::string>{"left@110", "right@170"}));
  ASSERT_EQ(s.tracker.visits().size(), 2u);
  const auto& right = s.tracker.visits()[0];
  const auto& left = s.tracker.visits()[1];
  EXPECT_EQ(right.id, "right") << "visits are in the order rooms were first entered";
  EXPECT_DOUBLE_EQ(right.entered_s, 2.0);
  EXPECT_NEAR(*right.explored_s, 17.0, 1e-9);
  EXPECT_NEAR(right.time_inside_s, 8.0, 1e-9);
  EXPECT_NEAR(*left.explored_s, 11.0, 1e-9);
  EXPECT_NEAR(left.time_inside_s, 6.0, 1e-9);
  EXPECT_EQ(s.tracker.explored_count(), 2);
  EXPECT_EQ(s.tracker.anomalous_explored_count(), 1);
}

TEST(RoomRule, DwellIsConfigurable) {
  RoomTracker tracker(two_rooms(), {.dwell_s = 0.0});
  const auto change = tracker.update(0.0, 0.0, {2, 1});
  ASSERT_TRUE(change.explored.has_value());
  EXPECT_EQ(*change.explored, "right");
  EXPECT_EQ(tracker.room_at({0, 1}), nullptr);
  EXPECT_EQ(tracker.room_at({-2, 1})->id, "left");
}
