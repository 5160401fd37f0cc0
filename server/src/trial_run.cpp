#include "trial_run.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <utility>

#include "vemx/common/clock.hpp"
#include "vemx/recording/trial_recording.hpp"

namespace vemx::server {

namespace {

/// Calls `f` when it goes out of scope, however the scope is left.
template <typename F>
struct AtExit {
  F f;
  ~AtExit() { f(); }
};
template <typename F>
AtExit(F) -> AtExit<F>;

}  // namespace

TrialRecord ended_record(TrialRecord record, const explorer::TrialSummary& summary) {
  const std::string& reason = summary.end_reason;
  // A trial stopped or interrupted says so; every other end (time_limit, explored, stuck, and a robot's own
  // stop: sensor_timeout, clock_jumped_back) is a finished trial.
  record.state = reason == "stopped" || reason == "interrupted" ? reason : "finished";
  record.end_reason = reason;
  record.sim_time_s = summary.sim_time_s;
  record.rooms_explored = summary.rooms_explored;
  record.anomaly_rooms_explored = summary.anomaly_rooms_explored;
  record.finished_utc = utc_now();
  return record;
}

TrialRecord failed_record(TrialRecord record, const std::string& error, const ProgressCounts& progress) {
  record.state = "failed";
  record.end_reason = "failed";
  record.error = error;
  progress.copy_to(record);
  record.finished_utc = utc_now();
  return record;
}

explorer::TrialReport run_server_trial(const TrialRunServices& services, explorer::RobotHost& host, const explorer::TrialConfig& config,
                                       const TrialRecord& record, std::optional<explorer::ModelCheckpoint> model, const std::string& memory,
                                       ProgressCounts& progress, const std::function<void(explorer::Trial&)>& started,
                                       const std::function<void()>& ended) {
  const std::string& trial_id = record.id;
  explorer::HostedRun hosted(host, config, std::move(model));
  explorer::Trial& trial = hosted.trial();
  // Asked for: the trial as an MCAP file in the trial store, written as it runs (readable up to its last
  // complete chunk if the server dies) and closed with its index when the trial ends, however it ends.
  std::optional<recording::TrialRecording> recording;
  if (config.record) {
    const std::filesystem::path path = services.trials.recording_path(trial_id);
    std::filesystem::create_directories(path.parent_path());
    recording.emplace(path.string(), recording::recording_options(config));
    hosted.add_view(*recording);
  }
  if (!memory.empty() && config.condition == explorer::Condition::lstm_learning) {
    // Each commit is a version of the memory; a store that cannot take one is logged, and the trial goes on.
    trial.set_learner_sink([&memories = services.memories, memory, trial_id, committed = std::uint64_t(0)](const explorer::LearnerCommit& c) mutable {
      try {
        memories.commit(memory, trial_id, c.weights, c.steps - committed);
        committed = c.steps;
      } catch (const std::exception& e) {
        spdlog::error("trial {}: memory {}: cannot commit the learner's weights at {:.0f} s: {}", trial_id, memory, c.t_s, e.what());
      }
    });
  }
  TrialProgress progress_store(services.trials, record, progress);
  trial.add_observer(&progress_store);
  TrialStream stream(trial_id, services.hub, trial);
  trial.add_observer(&stream);
  const AtExit end_of_run{[&] { ended(); }};  // however run() ends, and before the trial is destroyed
  started(trial);
  spdlog::info("trial {} running", trial_id);
  explorer::TrialReport report = trial.run();
  if (recording) {
    const recording::RecordingSummary r = recording->finish();
    if (!r.error.empty()) spdlog::error("trial {}: its recording stopped early: {}", trial_id, r.error);
  }
  return report;
}

}  // namespace vemx::server
