#pragma once
// One trial as a server's worker runs it: on its robot's host, recorded into the trial store where its
// settings ask for it, its learner's commits into the memory it is attached to, its progress stored and its
// events streamed. The trial manager decides when; this is what running a trial means.

#include <functional>
#include <optional>
#include <string>

#include "trial_observers.hpp"
#include "vemx/explorer/robot_host.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// What a run reaches beyond its trial: they outlive it.
struct TrialRunServices {
  TrialStore& trials;
  MemoryRegistry& memories;
  StreamHub& hub;
};

/// Runs trial `record` of `config` on `host` with `model`, learning into server memory `memory` where it is an
/// lstm-learning trial on one (empty: none), its progress counted into `progress`. `started` is called once
/// the trial exists, before it runs (from then on the caller may stop it or swap its model); `ended` once its
/// run has returned or thrown, before the trial is destroyed (no stop or swap may reach it after). On return
/// its robot has been stopped and dropped and its recording closed. Returns the report; throws what the host
/// and the trial throw.
explorer::TrialReport run_server_trial(const TrialRunServices& services, explorer::RobotHost& host, const explorer::TrialConfig& config,
                                       const TrialRecord& record, std::optional<explorer::ModelCheckpoint> model, const std::string& memory,
                                       ProgressCounts& progress, const std::function<void(explorer::Trial&)>& started,
                                       const std::function<void()>& ended);

/// `record` as it is stored once its trial ended with `summary`: its state (stopped, interrupted or
/// finished), end reason, robot time, rooms and the time it ended.
TrialRecord ended_record(TrialRecord record, const explorer::TrialSummary& summary);
/// `record` as it is stored once its trial failed with `error`: the robot time and rooms `progress` counted.
TrialRecord failed_record(TrialRecord record, const std::string& error, const ProgressCounts& progress);

}  // namespace vemx::server
