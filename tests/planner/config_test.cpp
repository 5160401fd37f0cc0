#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "../support/refusal.hpp"
#include "vemx/planner/curiosity.hpp"
#include "vemx/planner/exploration.hpp"

using namespace vemx;

namespace {

using vemx::test::refusal;

}  // namespace

TEST(ExplorationConfig, TheCostmapsRobotIsTheRobotDrivenWithItsOwnRadius) {
  robot::MotionLimits big;
  big.radius_m = 0.2;
  planner::ExplorationConfig config;
  config.costmap.robot_radius_m = 0.05;  // whatever the config says, the robot's radius wins
  const planner::ExplorationController controller(config, big);
  EXPECT_EQ(controller.config().costmap.robot_radius_m, 0.2);
  robot::MotionLimits huge;
  huge.radius_m = 0.6;
  EXPECT_EQ(refusal([&] { planner::ExplorationController c(config, huge); }),
            "exploration.costmap.inflation_radius_m: must be at least the robot radius")
      << "checked against the robot's radius (0.6), not the config's (0.05)";
}

TEST(ExplorationConfig, RangesComeFromTheFieldListNamingTheTrialSetting) {
  planner::ExplorationConfig c;
  EXPECT_EQ(refusal([&] { planner::validate(c); }), "accepted");
  c.planner_frequency = 101;
  EXPECT_EQ(refusal([&] { planner::validate(c); }), "exploration.planner_frequency: must be in (0, 100] Hz");
  c = {};
  c.map.prob_hit = 0.5;
  EXPECT_EQ(refusal([&] { planner::validate(c); }), "exploration.map.prob_hit: must be in (0.5, 1)") << "a hit must raise the occupancy";
  c = {};
  c.follower.lookahead_m = 0;
  EXPECT_EQ(refusal([&] { planner::validate(c); }), "exploration.follower.lookahead_m: must be positive");
  c = {};
  c.map.clamp_min = 0.98;
  EXPECT_EQ(refusal([&] { planner::validate(c); }), "exploration.map.clamp_max: must exceed exploration.map.clamp_min");
  planner::CuriosityConfig k;
  k.view_rays = 0;
  EXPECT_EQ(refusal([&] { planner::validate(k); }), "curiosity.view_rays: must be in [1, 1000]");
}
