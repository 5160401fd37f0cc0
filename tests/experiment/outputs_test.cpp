// write_outputs: every figure comes from this run's data (none is left from an earlier run or --collect), and
// Figures 6 (the map) and 7 (the trace) show one trial.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "../support/temp_dir.hpp"
#include "vemx/experiment/experiment.hpp"
#include "vemx/proto/frame.hpp"

namespace fs = std::filesystem;
using namespace vemx;
using namespace vemx::experiment;
using nlohmann::json;

namespace {

/// A test's own folder, removed when the test ends.
struct TempDir : vemx::test::TempDir {
  TempDir() : vemx::test::TempDir("vemx-outputs-test") {}
};

std::string read(const fs::path& file) {
  std::ifstream in(file);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A trial's result as run_experiment returns it: one room, two samples; with SSIM unless frontier.
TrialResult result(const std::string& condition, std::uint64_t seed, bool with_map) {
  const bool ssim = condition != "frontier";
  const json ssim_value = ssim ? json(0.9) : json(nullptr);
  json report = {{"summary",
                  {{"model_id", ssim ? "abc" : ""},
                   {"rooms_explored", 1},
                   {"anomaly_rooms_explored", 1},
                   {"wall_time_s", 3.0},
                   {"sim_time_s", 60.0},
                   {"coverage_m2", 20.0}}},
                 {"rooms",
                  {{{"id", "r1"},
                    {"kind", "noisy_tv"},
                    {"anomalous", true},
                    {"explored", true},
                    {"time_inside_s", 12.0},
                    {"ssim_samples", ssim ? 2 : 0},
                    {"ssim_mean", ssim_value},
                    {"ssim_std", ssim ? json(0.01) : json(nullptr)}}}},
                 {"forgetting", json::array()},
                 {"settings", {{"curiosity.ssim_threshold", "0.92"}}},
                 {"time_series",
                  {{{"t_s", 0.0}, {"x", 0.0}, {"y", 0.0}, {"yaw", 0.0}, {"coverage_m2", 0.0}, {"room", nullptr}, {"ssim", nullptr}},
                   {{"t_s", 1.0}, {"x", 1.0}, {"y", 0.5}, {"yaw", 0.1}, {"coverage_m2", 1.0}, {"room", "r1"}, {"ssim", ssim_value}}}}};
  TrialResult r{condition, seed, "t00000" + std::to_string(seed), report, std::nullopt, nullptr};
  if (with_map) {
    wire::MapSnapshot map;
    map.set_width(4);
    map.set_height(3);
    map.set_resolution_m(0.5);
    map.set_cells_rle(proto::encode_cells_rle(std::vector<std::int8_t>(12, 0)));
    r.map = map;
  }
  return r;
}

ExperimentPlan plan_in(const fs::path& out, std::vector<std::string> conditions) {
  ExperimentPlan plan;
  plan.conditions = std::move(conditions);
  plan.seeds = {1, 2};
  plan.minutes = 1;
  plan.out = out;
  return plan;
}

}  // namespace

TEST(Outputs, FiguresSixAndSevenShowTheSameTrial) {
  TempDir dir;
  const ExperimentPlan plan = plan_in(dir.path, {"frontier", "lstm-inference"});
  // Seed 1 resumed (no map streamed), seed 2 run now: both figures show seed 2.
  const std::vector<TrialResult> results = {result("frontier", 1, true), result("frontier", 2, true), result("lstm-inference", 1, false),
                                            result("lstm-inference", 2, true)};
  write_outputs(plan, results, summarize(plan, results));
  const json meta = json::parse(read(dir.path / "ssim_map.json"));
  EXPECT_EQ(meta.at("condition"), "lstm-inference");
  EXPECT_EQ(meta.at("seed"), 2);
  const std::string trace = read(dir.path / "ssim_trace.csv");
  EXPECT_EQ(trace, "condition,seed,t_s,ssim,room,kind,anomalous\nlstm-inference,2,0,,,,false\nlstm-inference,2,1,0.9,r1,noisy_tv,true\n");
  for (const char* f : {"ssim_map.png", "ssim_trace.png", "ssim_by_kind.png", "rooms.png"}) EXPECT_TRUE(fs::exists(dir.path / f)) << f;
}

TEST(Outputs, NoFigureIsLeftWhoseDataThisRunHasNot) {
  TempDir dir;
  const ExperimentPlan both = plan_in(dir.path, {"frontier", "lstm-inference"});
  const std::vector<TrialResult> first = {result("frontier", 1, true), result("lstm-inference", 1, true)};
  write_outputs(both, first, summarize(both, first));
  for (const char* f : {"ssim_map.png", "ssim_map.json", "ssim_map_grid.png", "ssim_trace.csv", "ssim_by_kind.csv", "ssim_by_kind.png"})
    ASSERT_TRUE(fs::exists(dir.path / f)) << f;

  // --collect of the same folder, the lstm-inference report gone: no SSIM, no map.
  const std::vector<TrialResult> collected = {result("frontier", 1, false)};
  const auto written = write_outputs(both, collected, summarize(both, collected, {}, {"lstm-inference-seed1"}));
  for (const char* f : {"ssim_map.png", "ssim_map.pdf", "ssim_map.json", "ssim_map.csv", "ssim_map_grid.png", "ssim_trace.csv", "ssim_trace.png",
                        "ssim_trace.pdf", "ssim_by_kind.csv", "ssim_by_kind.png", "ssim_by_kind.pdf"})
    EXPECT_FALSE(fs::exists(dir.path / f)) << f << " is left from the run before";
  for (const char* f : {"rooms.png", "rooms.pdf", "rooms.csv", "summary.md", "summary.json"}) EXPECT_TRUE(fs::exists(dir.path / f)) << f;
  for (const fs::path& f : written) EXPECT_TRUE(fs::exists(f)) << f << " is listed as written";

  // A trial with SSIM but no room scored: no ssim_by_kind.csv of a header alone, nor its figure.
  std::vector<TrialResult> unscored = {result("lstm-inference", 1, false)};
  unscored[0].report["rooms"][0]["ssim_samples"] = 0;
  write_outputs(both, unscored, summarize(both, unscored));
  EXPECT_FALSE(fs::exists(dir.path / "ssim_by_kind.csv"));
  EXPECT_FALSE(fs::exists(dir.path / "ssim_by_kind.png"));
  EXPECT_TRUE(fs::exists(dir.path / "ssim_trace.png"));
}
