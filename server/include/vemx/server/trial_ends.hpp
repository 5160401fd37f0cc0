#pragma once
// Trials' ends into the trial store, kept in memory while the store cannot take them.

#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// Stores a trial's end: its final record, with its report where it has one. When the store fails (a full
/// disk, a read-only file system) the end is kept in memory, served from here, and offered to the store
/// again every kStoreRetryPeriod by a thread of its own until it is taken.
class TrialEnds {
 public:
  static constexpr auto kStoreRetryPeriod = std::chrono::seconds(2);
  struct End {
    TrialRecord record;
    std::optional<StoredReport> report;
  };

  explicit TrialEnds(TrialStore& store);
  ~TrialEnds();  ///< stop()s if not done yet
  TrialEnds(const TrialEnds&) = delete;
  TrialEnds& operator=(const TrialEnds&) = delete;

  /// Stores the end, or keeps it when the store refuses it. Never throws.
  void store(const TrialRecord& record, std::optional<StoredReport> report);
  /// The record of a kept end (the store's row of it still reads queued or running); none when not kept.
  std::optional<TrialRecord> kept_record(const std::string& trial_id) const;
  /// A kept end as a whole; none when not kept.
  std::optional<End> kept(const std::string& trial_id) const;
  std::size_t kept_count() const;
  /// Stops the retrier, offers what is kept once more and logs what the store still refuses (lost with the process).
  void stop();

 private:
  void retry();
  /// Offers every kept end to the store once; returns how many are still kept.
  std::size_t store_kept();
  void write(const End& end);

  TrialStore& store_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, End> kept_;  ///< by trial id
  bool stopping_ = false;
  std::thread retrier_;
};

}  // namespace vemx::server
