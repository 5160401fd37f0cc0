#pragma once
// The server's record of trials: DATA/trials.sqlite (WAL), one row per trial with its request, state and,
// once it ends, its report (the JSON of vemx-explore) and map.png. Survives restarts; a trial left
// running or queued by a crash is marked interrupted when the store opens. A trial recorded (the setting
// `record`) keeps its MCAP file beside it, DATA/recordings/ID.mcap, written as it runs.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vemx/common/robot_kinds.hpp"
#include "vemx/explorer/report.hpp"

namespace vemx::server {

struct TrialRecord {
  std::string id;     ///< "t000001": ordered by creation
  std::string state;  ///< queued, running, finished, stopped, interrupted, failed, cancelled
  std::string world;
  std::string condition;
  std::uint64_t seed = 0;
  double minutes = 0.0;
  std::string model_id;      ///< empty for frontier
  std::string options_json;  ///< the request's option overrides, as a JSON object
  std::string created_utc;
  std::string finished_utc;
  std::string end_reason;
  std::string error;
  double sim_time_s = 0.0;
  int rooms_explored = 0;
  int anomaly_rooms_explored = 0;
  std::string robot{kSimRobot};  ///< the robot driven: its kind, or its exclusive name ("ros2 domain D namespace /NS")
  std::string memory;            ///< the server memory it attached to; empty for none
  /// The size of its recording on disk (growing while it runs), when it has one; read from the file, not stored.
  std::optional<std::uint64_t> recording_bytes;
};

/// A finished trial's report.json, map.png, map.pgm and map.yaml, as vemx-explore writes them; pgm and yaml
/// are also empty for a trial stored before the server kept them.
using StoredReport = explorer::ReportFiles;

class TrialStore {
 public:
  /// Opens or creates DIR/trials.sqlite. Throws std::runtime_error when it cannot.
  explicit TrialStore(const std::filesystem::path& data_dir);
  ~TrialStore();

  /// Assigns the next id, stores the record as given (its id is set) and returns the id.
  std::string insert(TrialRecord record);
  /// Rewrites the mutable fields of a record (state, end, progress, model).
  void update(const TrialRecord& record);
  /// Stores the report with the final record, in one transaction.
  void finish(const TrialRecord& record, const StoredReport& report);
  std::optional<TrialRecord> get(const std::string& id) const;
  /// Newest first.
  std::vector<TrialRecord> list(std::size_t limit) const;
  std::optional<StoredReport> report(const std::string& id) const;
  /// Trials no longer queued or running.
  std::size_t count_ended() const;
  /// Where trial `id`'s recording is (or would be) kept: DATA/recordings/ID.mcap.
  std::filesystem::path recording_path(const std::string& id) const;
  /// Records left queued or running by a previous process: marked `interrupted` (running) or `cancelled`.
  int close_unfinished();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::server
