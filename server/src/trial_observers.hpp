#pragma once
// What the trial manager hangs on a running trial, each independent of the others' order: its progress
// (counted and stored every 2 s of wall time) and its stream (events into wire messages for subscribers).

#include <atomic>
#include <chrono>
#include <string>

#include "vemx/explorer/trial.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// A trial's progress as list() and get() show it while it runs; written by its TrialProgress, read by any thread.
struct ProgressCounts {
  std::atomic<double> sim_time_s{0.0};
  std::atomic<int> tick{0};
  std::atomic<int> rooms_explored{0};
  std::atomic<int> anomaly_rooms_explored{0};
  /// Writes the robot time and rooms counted so far into `record`.
  void copy_to(TrialRecord& record) const {
    record.sim_time_s = sim_time_s.load();
    record.rooms_explored = rooms_explored.load();
    record.anomaly_rooms_explored = anomaly_rooms_explored.load();
  }
};

/// Counts a running trial's robot time, ticks and rooms into `counts`, and stores them with its record every
/// kProgressStorePeriod of wall time, so that a crash leaves the trial's progress until then, not zero
/// (PROTOCOL.md §5.3). A store that fails is logged once per outage; the trial goes on.
class TrialProgress final : public explorer::TrialObserver {
 public:
  static constexpr auto kProgressStorePeriod = std::chrono::seconds(2);
  TrialProgress(TrialStore& store, TrialRecord record, ProgressCounts& counts);
  void on_event(const explorer::TrialEvent& e) override;

 private:
  TrialStore& store_;
  TrialRecord record_;
  ProgressCounts& counts_;
  std::chrono::steady_clock::time_point last_stored_;
  bool failing_ = false;
};

/// Turns a trial's events into its stream messages (PROTOCOL.md §6.2), building each only when someone
/// subscribes to it. FrontiersEvent is not streamed; the end is published by the manager once the report is stored.
class TrialStream final : public explorer::TrialObserver {
 public:
  /// `trial`: whose map the MAP stream sends; it outlives the stream's events.
  TrialStream(std::string trial_id, StreamHub& hub, const explorer::Trial& trial);
  void on_event(const explorer::TrialEvent& e) override;

 private:
  void publish_map(const explorer::TrialEvent& e);

  const std::string id_;
  StreamHub& hub_;
  const explorer::Trial& trial_;
};

/// The END event of a trial: its tick, robot time, why it ended and the state it is stored in.
void publish_end(StreamHub& hub, const std::string& trial_id, int tick, double t_s, const std::string& reason, const std::string& state);

}  // namespace vemx::server
