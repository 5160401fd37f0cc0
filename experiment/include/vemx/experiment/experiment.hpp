#pragma once
// The paper's experiment: every condition on the same seeds (so the same start poses), trials run on a
// vemx-server, each report kept as it arrives, and the summary the paper reports (anomaly vs plain rooms
// per condition, Fisher's exact test) with its figures.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx/client/client.hpp"

namespace vemx::experiment {

struct ExperimentPlan {
  std::vector<std::string> conditions;  ///< frontier, vae, lstm-inference, lstm-learning
  std::vector<std::uint64_t> seeds;
  double minutes = 12.0;  ///< the paper's
  std::string world = "eight_rooms";
  std::map<std::string, std::string> options;  ///< trial settings for every trial
  std::filesystem::path out;
  /// A server memory the lstm-learning trials learn into, one after another in seed order (a robot's days);
  /// created from baseline-convlstm when the server has none of that name. Empty: each trial learns alone.
  std::string memory;
  /// Where the trials run: "server" (a vemx-server: the one --server names, or one of its own) or "slurm" (a
  /// Slurm job array, each task one trial run by vemx-explore on a node).
  std::string backend = "server";
};

/// "1-10", "101-110" or "1,4,9" (also mixed: "1-3,7"). Throws std::invalid_argument naming --seeds.
std::vector<std::uint64_t> parse_seeds(const std::string& text);
/// Comma-separated condition names; throws std::invalid_argument naming --conditions for an unknown one.
std::vector<std::string> parse_conditions(const std::string& text);

struct TrialResult {
  std::string condition;
  std::uint64_t seed = 0;
  std::string trial_id;
  nlohmann::json report;
  /// The last map streamed while it ran on a server (kept beside its report as map_snapshot.pb, so a resumed
  /// experiment or --collect draws Figure 6 from it too); absent for a Slurm task's trial.
  std::optional<wire::MapSnapshot> map;
  /// Where it ran, as OUT/trials/NAME/placement.json records it: backend and trial_id on a server; backend, node,
  /// slurm_job_id, slurm_array_task_id, log and exit_code for a Slurm task. Null where the file is absent.
  nlohmann::json placement;
};

struct Progress {
  std::size_t done = 0, total = 0;
  std::vector<std::string> running;  ///< "condition seed S"
  double elapsed_s = 0.0;
};

/// A trial's name in the plan and its folder: CONDITION-seedS.
std::string trial_name(const std::string& condition, std::uint64_t seed);
/// Where one trial's report.json, map.png, placement.json and map_snapshot.pb go: OUT/trials/NAME.
std::filesystem::path trial_dir(const ExperimentPlan& plan, const std::string& name);
std::filesystem::path trial_dir(const ExperimentPlan& plan, const std::string& condition, std::uint64_t seed);

/// OUT/plan.json: the plan and every trial of it (index, condition, seed, folder), in plan order: what a Slurm
/// task reads to know its trial, and what --collect reads to know what is missing.
void write_plan(const ExperimentPlan& plan);
/// Reads DIR/plan.json (its out becomes DIR); throws std::invalid_argument naming the file and the field.
ExperimentPlan read_plan(const std::filesystem::path& dir);

/// What an earlier run left in OUT: the trials with a complete report (with their placement and streamed map),
/// in plan order, and the names of those without one.
struct Collected {
  std::vector<TrialResult> results;
  std::vector<std::string> missing;
};
Collected collect_reports(const ExperimentPlan& plan);

/// A setting a resumed experiment asks for that its earlier trials did not run with: `setting` as the command
/// line names it ("--minutes", "--world", "--memory", "--set NAME"), its value then and now ("not set" for a
/// --set the other run did not give; where `earlier` comes from a report, that report's folder follows it).
struct SettingChange {
  std::string setting, earlier, now;
  bool operator==(const SettingChange&) const = default;
};
/// What differs between the settings `asked` gives and those of the trials in OUT that a run of it would
/// reuse (those with a report): OUT/plan.json's world, minutes, --set options and memory, and each such
/// report's world, --set settings (numbers compared as numbers) and robot time (longer than `asked` allows).
/// Empty when no report would be reused or every setting agrees: then the run resumes.
std::vector<SettingChange> resume_changes(const ExperimentPlan& asked);

/// Runs every (condition, seed) whose report is not in OUT yet, at most `parallel` at once (with a memory,
/// its lstm-learning trials one at a time, in seed order), writing each
/// report as its trial ends; returns every result, earlier runs' included, in plan order. Stops starting
/// trials (and stops the running ones) once `interrupted` returns true; throws std::runtime_error naming
/// the trial when one fails, and client errors when the server refuses or the connection fails (ConnectionError
/// within 0.2 s of the loss, also while it waits for running trials). Progress is first reported once the first
/// trial has started (a refusal of the plan's settings comes before it).
std::vector<TrialResult> run_experiment(client::Client& client, const ExperimentPlan& plan, int parallel,
                                        const std::function<void(const Progress&)>& progress, const std::function<bool()>& interrupted);

/// Per condition: trials, anomaly_rooms, plain_rooms, anomaly_share, first_room_anomalous, p_vs_frontier,
/// p_vs_lstm_inference (Fisher's exact test, two-sided; null where not applicable), wall_time_s, sim_time_s,
/// coverage_m2_mean, time_in_rooms_by_kind_s (mean seconds per trial inside rooms of each kind), model_ids (the
/// sha256 of each checkpoint its trials started with) and forgetting (lstm-learning: the learner's mean
/// held-out SSIM at the start and after leaving anomalous and plain rooms; null without forgetting samples).
/// With a memory: memory, its name and versions (PROTOCOL.md §5.7's MemoryVersion fields, each learnt one
/// with the seed, anomaly_rooms and plain_rooms of the trial that committed it, where that trial is a result).
/// At the top: backend, slurm_job_ids (the jobs that ran the trials), trials (condition, seed, trial_id,
/// rooms_explored, anomaly_rooms and the placement's node, slurm_job_id, slurm_array_task_id, per trial),
/// missing (the plan's trials without a report), options (the plan's overrides), settings (every effective trial setting the reports agree on)
/// and settings_differing (name -> the values, for any setting that differed between trials).
nlohmann::json summarize(const ExperimentPlan& plan, const std::vector<TrialResult>& results,
                         const std::vector<wire::MemoryVersion>& memory_versions = {}, const std::vector<std::string>& missing = {});

/// Why the figures cannot be drawn here (no Python 3 with matplotlib and numpy: the Docker image has none), or
/// none when they can. write_outputs() then writes everything but the figures.
std::optional<std::string> figures_unavailable();

/// In OUT: summary.md and summary.json; the figures' data as CSV (rooms.csv, ssim_by_kind.csv, ssim_trace.csv,
/// forgetting.csv with lstm-learning, memory_versions.csv with a memory, ssim_map.csv + ssim_map.json + ssim_map_grid.png with a streamed map);
/// and the figures drawn from them by scripts/plot_experiment.py (matplotlib) as PNG and PDF: rooms,
/// ssim_by_kind, ssim_trace, ssim_map, forgetting, memory_versions, where figures_unavailable() says none. Returns the files
/// written; throws std::runtime_error when a file cannot be written or the plotting fails.
std::vector<std::filesystem::path> write_outputs(const ExperimentPlan& plan, const std::vector<TrialResult>& results, const nlohmann::json& summary);

}  // namespace vemx::experiment
