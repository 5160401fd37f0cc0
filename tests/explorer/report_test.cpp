#include "vemx/explorer/report.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

using namespace vemx;

namespace {

explorer::TrialReport sample_report() {
  explorer::TrialReport r;
  r.summary = {"lstm-inference", "eight_rooms", 7, 720.0, 9.5, 66.1, 180.25, 1, 2, 1, "time_limit", {0.5, -1.25, 0.75}, "ab12"};
  r.rooms.push_back({"east_north", "none", false, true, 92.6, 97.6, 27.4, 274, 0.97, 0.01});
  r.rooms.push_back({"east_south", "dynamic_objects", true, false, 300.0, std::nullopt, 3.0, 0, std::nullopt, std::nullopt});
  r.model_swaps.push_back({400.5, 4005, "cd34"});
  r.summary.clips_skipped = 3;
  r.robot.kind = "ros2";
  r.robot.details = {{"domain", "7"}, {"namespace", "tb3_0"}};
  r.robot.topics = {{"/tb3_0/scan", "sensor_msgs/msg/LaserScan", 3600, 5.0}};
  r.robot.rejected = {{"odom: pose.pose.orientation: not a unit quaternion (norm 2.000000)", 2}};
  r.rooms_source = "rooms file";
  r.settings = {{"curiosity.ssim_threshold", "0.92"}, {"memory.score_every_ticks", "2"}};
  r.time_series.push_back({0.0, 0.5, -1.25, 0.75, 0.0, std::nullopt, std::nullopt});
  r.time_series.push_back({1.0, 0.6, -1.2, 0.7, 12.5, std::string("east_north"), 0.93});
  r.final_map = planner::OccupancyGrid(0.05, {-1, -1}, 40, 30, planner::OccupancyGrid::free);
  r.path = {{0.5, -1.25, 0.75}, {0.6, -1.2, 0.7}};
  r.room_layout = {{"east_north", "none", false, {{0, 0}, {1, 0}, {1, 1}, {0, 1}}}};
  return r;
}

}  // namespace

TEST(Report, JsonRoundTrips) {
  const explorer::TrialReport original = sample_report();
  const nlohmann::json j = explorer::to_json(original);
  EXPECT_EQ(j["schema_version"], 6);
  EXPECT_EQ(j["settings"]["curiosity.ssim_threshold"], "0.92");
  EXPECT_EQ(j["summary"]["model_id"], "ab12");
  EXPECT_EQ(j["rooms"][0]["ssim_samples"], 274);
  EXPECT_TRUE(j["rooms"][1]["ssim_mean"].is_null());
  EXPECT_EQ(j["model_swaps"][0]["tick"], 4005);
  EXPECT_EQ(j["summary"]["end_reason"], "time_limit");
  EXPECT_TRUE(j["rooms"][1]["explored_s"].is_null());
  EXPECT_TRUE(j["time_series"][0]["room"].is_null());
  EXPECT_DOUBLE_EQ(j["time_series"][1]["ssim"].get<double>(), 0.93);
  const explorer::TrialReport back = explorer::report_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(explorer::to_json(back), j);
  EXPECT_EQ(back.summary.seed, 7u);
  EXPECT_EQ(back.rooms[1].kind, "dynamic_objects");
  EXPECT_FALSE(back.rooms[1].explored_s.has_value());
  EXPECT_EQ(*back.time_series[1].room, "east_north");
  EXPECT_EQ(back.model_swaps[0].model_id, "cd34");
  EXPECT_EQ(*back.rooms[0].ssim_mean, 0.97);
  EXPECT_EQ(back.settings, original.settings);
  EXPECT_EQ(j["summary"]["clips_skipped"], 3);
  EXPECT_EQ(j["robot"]["details"]["namespace"], "tb3_0");
  EXPECT_EQ(j["robot"]["topics"][0]["messages"], 3600);
  EXPECT_EQ(back.robot.rejected, original.robot.rejected);
  EXPECT_EQ(back.rooms_source, "rooms file");
}

TEST(Report, ReadingRefusesMissingOrWrongFieldsByName) {
  nlohmann::json j = explorer::to_json(sample_report());
  j["summary"].erase("bumps");
  try {
    explorer::report_from_json(j);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "report: missing field 'summary.bumps'");
  }
  j = explorer::to_json(sample_report());
  j["rooms"][0]["anomalous"] = "yes";
  EXPECT_THROW(explorer::report_from_json(j), std::runtime_error);
  j = explorer::to_json(sample_report());
  j["schema_version"] = 1;
  EXPECT_THROW(explorer::report_from_json(j), std::runtime_error);
  j = explorer::to_json(sample_report());
  j["settings"]["memory.score_every_ticks"] = 2;
  try {
    explorer::report_from_json(j);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "report: field 'settings.memory.score_every_ticks' has the wrong type");
  }
}

TEST(Report, WritesJsonAndPngAtomically) {
  const auto dir = std::filesystem::temp_directory_path() / "vemx_report_test";
  std::filesystem::remove_all(dir);
  explorer::write_report(sample_report(), dir);
  EXPECT_TRUE(std::filesystem::exists(dir / "report.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "report.json.tmp"));
  std::ifstream png(dir / "map.png", std::ios::binary);
  char magic[8] = {};
  png.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  std::ifstream json(dir / "report.json");
  EXPECT_EQ(nlohmann::json::parse(json), explorer::to_json(sample_report()));
  std::filesystem::remove_all(dir);
}

TEST(Report, AReportWithoutAMapStillHasAPng) {
  // A trial whose robot faulted before the first map (a ROS 2 robot that went silent at once).
  explorer::TrialReport report = sample_report();
  report.final_map = planner::OccupancyGrid();
  const std::vector<unsigned char> png = explorer::render_map_png(report);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
}
