// plan.json (what --collect and each Slurm task read) and collect_reports (what counts as a finished trial).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "../support/temp_dir.hpp"
#include "vemx/experiment/experiment.hpp"
#include "vemx/experiment/slurm.hpp"

namespace fs = std::filesystem;
using namespace vemx::experiment;
using nlohmann::json;

namespace {

/// A test's own folder, removed when the test ends.
struct TempDir : vemx::test::TempDir {
  TempDir() : vemx::test::TempDir("vemx-plan-test") {}
};

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

ExperimentPlan small_plan(const fs::path& out) {
  ExperimentPlan plan;
  plan.conditions = {"frontier", "lstm-inference"};
  plan.seeds = {3, 7};
  plan.minutes = 2.5;
  plan.world = "noisy_tv";
  plan.options = {{"curiosity.paper_gain", "250"}};
  plan.backend = "slurm";
  plan.out = out;
  return plan;
}

const std::string kReport = R"({"summary": {"rooms_explored": 2, "anomaly_rooms_explored": 1}, "settings": {}})";

}  // namespace

TEST(Plan, WrittenAndReadBackWithEveryTrialInPlanOrder) {
  TempDir dir;
  write_plan(small_plan(dir.path));
  const ExperimentPlan back = read_plan(dir.path);
  EXPECT_EQ(back.conditions, (std::vector<std::string>{"frontier", "lstm-inference"}));
  EXPECT_EQ(back.seeds, (std::vector<std::uint64_t>{3, 7}));
  EXPECT_EQ(back.minutes, 2.5);
  EXPECT_EQ(back.world, "noisy_tv");
  EXPECT_EQ(back.options, (std::map<std::string, std::string>{{"curiosity.paper_gain", "250"}}));
  EXPECT_EQ(back.backend, "slurm");
  EXPECT_EQ(back.out, dir.path);
  std::ifstream in(dir.path / "plan.json");
  const json doc = json::parse(in);
  ASSERT_EQ(doc.at("trials").size(), 4u);
  EXPECT_EQ(doc.at("trials")[1], (json{{"index", 1}, {"condition", "frontier"}, {"seed", 7}, {"dir", "trials/frontier-seed7"}}));
  EXPECT_EQ(doc.at("trials")[2].at("dir"), "trials/lstm-inference-seed3");
}

TEST(Plan, ABadPlanIsRefusedNamingTheFileAndTheField) {
  TempDir dir;
  const std::string file = (dir.path / "plan.json").string();
  auto refusal = [&] {
    try {
      read_plan(dir.path);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal(), file + ": cannot be read (is " + dir.path.string() + " a vemx experiment's folder?)");
  write(file, "{\"plan_version\": 1,");
  EXPECT_EQ(refusal(), file + ": not JSON");
  write_plan(small_plan(dir.path));
  std::ifstream in(file);
  json doc = json::parse(in);
  doc.erase("seeds");
  write(file, doc.dump());
  EXPECT_EQ(refusal(), file + ": no field 'seeds'");
  doc["seeds"] = "1-3";
  write(file, doc.dump());
  EXPECT_EQ(refusal(), file + ": field 'seeds' has the wrong type (string)");
  doc["seeds"] = {1, 2};
  doc["plan_version"] = 2;
  write(file, doc.dump());
  EXPECT_EQ(refusal(), file + ": field 'plan_version' is 2; this vemx reads version 1");
}

TEST(Plan, OnlyACompleteReportCountsAndItsPlacementComesWithIt) {
  TempDir dir;
  const ExperimentPlan plan = small_plan(dir.path);
  write(dir.path / "trials/frontier-seed3/report.json", kReport);
  write(dir.path / "trials/frontier-seed3/placement.json",
        R"({"backend": "slurm", "node": "n12", "slurm_job_id": 41, "slurm_array_task_id": 0, "exit_code": 0})");
  write(dir.path / "trials/frontier-seed7/report.json", kReport.substr(0, 30));                          // cut short
  write(dir.path / "trials/lstm-inference-seed3/report.json", R"({"summary": {"rooms_explored": 1}})");  // no settings
  write(dir.path / "trials/lstm-inference-seed7/report.json", kReport);
  write(dir.path / "trials/lstm-inference-seed7/placement.json", R"({"backend": "server", "trial_id": "t000009"})");
  const Collected c = collect_reports(plan);
  EXPECT_EQ(c.missing, (std::vector<std::string>{"frontier-seed7", "lstm-inference-seed3"}));
  ASSERT_EQ(c.results.size(), 2u);
  EXPECT_EQ(c.results[0].condition, "frontier");
  EXPECT_EQ(c.results[0].seed, 3u);
  EXPECT_EQ(c.results[0].placement.at("node"), "n12");
  EXPECT_EQ(c.results[0].trial_id, "");
  EXPECT_EQ(c.results[1].trial_id, "t000009");
}

namespace {

/// A report as the explorer writes one, for the resume check: its world, robot time and settings.
std::string report_with(const std::string& world, double sim_time_s, const json& settings) {
  return json{{"summary", {{"world", world}, {"sim_time_s", sim_time_s}, {"rooms_explored", 2}, {"anomaly_rooms_explored", 1}}},
              {"settings", settings}}
      .dump();
}

}  // namespace

TEST(Resume, NothingDiffersWhenTheSameSettingsAreAskedAgain) {
  TempDir dir;
  ExperimentPlan plan = small_plan(dir.path);
  write_plan(plan);
  write(dir.path / "trials/frontier-seed3/report.json", report_with("noisy_tv", 150, {{"curiosity.paper_gain", "250"}}));
  EXPECT_EQ(resume_changes(plan), std::vector<SettingChange>{});
  plan.options["curiosity.paper_gain"] = "250.0";  // the same number, written otherwise
  EXPECT_EQ(resume_changes(plan), std::vector<SettingChange>{});
  plan.seeds = {3, 7, 9};  // more seeds: the earlier trials are still the same trials
  plan.conditions = {"frontier"};
  EXPECT_EQ(resume_changes(plan), std::vector<SettingChange>{});
}

TEST(Resume, EachChangedSettingIsNamedWithItsValueThenAndNow) {
  TempDir dir;
  ExperimentPlan plan = small_plan(dir.path);
  plan.minutes = 2;
  plan.options = {};
  write_plan(plan);
  write(dir.path / "trials/frontier-seed3/report.json", report_with("noisy_tv", 120, {{"exploration.frontier.gain_scale", "1"}}));
  ExperimentPlan asked = plan;
  asked.minutes = 1;
  asked.world = "eight_rooms";
  asked.memory = "lab";
  asked.options = {{"exploration.frontier.gain_scale", "2"}};
  EXPECT_EQ(resume_changes(asked), (std::vector<SettingChange>{{"--world", "noisy_tv", "eight_rooms"},
                                                               {"--minutes", "2", "1"},
                                                               {"--set exploration.frontier.gain_scale", "not set", "2"},
                                                               {"--memory", "none", "lab"}}));
  // A --set the earlier run gave and this one does not.
  write_plan(
      ExperimentPlan{plan.conditions, plan.seeds, plan.minutes, plan.world, {{"exploration.frontier.gain_scale", "2"}}, plan.out, "", "slurm"});
  EXPECT_EQ(resume_changes(plan), (std::vector<SettingChange>{{"--set exploration.frontier.gain_scale", "2", "not set"}}));
}

TEST(Resume, TheReportsThemselvesAreCheckedWhereThePlanWasRewritten) {
  TempDir dir;
  ExperimentPlan plan = small_plan(dir.path);
  plan.minutes = 1;
  plan.options = {{"exploration.frontier.gain_scale", "2"}};
  write_plan(plan);  // as the vemx before this check rewrote it, over reports of 2 minutes with gain_scale 1
  write(dir.path / "trials/lstm-inference-seed7/report.json", report_with("noisy_tv", 120, {{"exploration.frontier.gain_scale", "1"}}));
  EXPECT_EQ(resume_changes(plan),
            (std::vector<SettingChange>{{"--minutes", "at least 2 (trials/lstm-inference-seed7/report.json)", "1"},
                                        {"--set exploration.frontier.gain_scale", "1 (trials/lstm-inference-seed7/report.json)", "2"}}));
}

TEST(Resume, AFolderWithoutReportsHasNothingToReuse) {
  TempDir dir;
  ExperimentPlan plan = small_plan(dir.path);
  write_plan(plan);
  plan.minutes = 7;
  EXPECT_EQ(resume_changes(plan), std::vector<SettingChange>{});
}

TEST(Resume, AStreamedMapIsReadBackWithItsReportAndDroppedWhenASlurmTaskRedoesIt) {
  TempDir dir;
  const ExperimentPlan plan = small_plan(dir.path);
  vemx::wire::MapSnapshot map;
  map.set_width(3);
  map.set_height(2);
  map.set_resolution_m(0.05);
  write(dir.path / "trials/frontier-seed3/report.json", kReport);
  write(dir.path / "trials/frontier-seed3/map_snapshot.pb", map.SerializeAsString());
  write(dir.path / "trials/lstm-inference-seed7/report.json", kReport);
  write(dir.path / "trials/lstm-inference-seed7/map_snapshot.pb", "not a map snapshot \xff\xff");
  const Collected c = collect_reports(plan);
  ASSERT_EQ(c.results.size(), 2u);
  ASSERT_TRUE(c.results[0].map.has_value());
  EXPECT_EQ(c.results[0].map->width(), 3u);
  EXPECT_EQ(c.results[0].map->resolution_m(), 0.05);
  EXPECT_FALSE(c.results[1].map.has_value()) << "a snapshot that cannot be read draws no Figure 6";

  // A Slurm task running a trial again (its vemx-explore, here one that fails) removes the map an earlier
  // server run left, which is not of the trial it runs.
  const fs::path trial = dir.path / "trials/frontier-seed3";
  fs::remove(trial / "report.json");
  write(dir.path / "slurm/submission-1.json",
        json{{"world", "noisy_tv"},
             {"minutes", 2.5},
             {"options", json::object()},
             {"tasks", {{{"trial", "frontier-seed3"}, {"condition", "frontier"}, {"seed", 3}, {"dir", trial.string()}}}}}
            .dump());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  EXPECT_NE(run_slurm_task(dir.path / "slurm/submission-1.json", 0, "/bin/false"), 0);
  testing::internal::GetCapturedStdout();
  testing::internal::GetCapturedStderr();
  EXPECT_FALSE(fs::exists(trial / "map_snapshot.pb"));
  EXPECT_TRUE(collect_reports(plan).missing == (std::vector<std::string>{"frontier-seed3", "frontier-seed7", "lstm-inference-seed3"}));
}
