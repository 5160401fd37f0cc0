#pragma once
// Runs trials: a bounded queue and N worker threads, one trial per thread (LibTorch at one thread each).
// A trial's events go to the stream hub; its report goes to the trial store when it ends.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/server/config.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

struct TrialRequest {
  std::string world;
  std::string condition;
  std::uint64_t seed = 0;
  double minutes = 0.0;                        ///< 0: the server's default
  std::string model;                           ///< tag or id; empty: the condition's default
  std::map<std::string, std::string> options;  ///< dotted trial settings; "robot.NAME": the robot host's
  std::string robot = "sim";                   ///< the kind of robot: sim, ros2
  std::optional<int> domain;                   ///< ros2: the DDS domain; none: the server's default
  std::string ros_namespace;                   ///< ros2
  std::string rooms_yaml;                      ///< ros2: a rooms file's text; empty: no rooms
  /// A server memory to attach to (lstm-learning learns into it, lstm-inference scores with its newest
  /// version); empty: the model's private copy.
  std::string memory;
};

struct TrialCounts {
  std::size_t running = 0;
  std::size_t queued = 0;
};

class TrialManager {
 public:
  /// Trials run on robots `hosts` provide; they and `memories` must outlive the manager, which becomes the
  /// listener of `memories`' new versions (they go to the attached inference trials and the MEMORY stream).
  TrialManager(const ServerConfig& config, TrialStore& trials, model_store::ModelStore& models, MemoryRegistry& memories, StreamHub& hub,
               const explorer::RobotHosts& hosts);
  ~TrialManager();  ///< shuts down if not done yet

  /// Validates and queues a trial; returns its id and its place in the queue (0: a worker takes it at once).
  /// Throws, in the order of PROTOCOL.md §5.2: FailedPrecondition (a robot this server does not drive),
  /// NotFound (world, model, memory), InvalidArgument (naming the field), IncompatibleModel, FailedPrecondition
  /// (the robot is taken by another trial, the memory by another learning trial), ShuttingDown, QueueFull
  /// (vemx/server/errors.hpp).
  std::pair<std::string, std::size_t> start(const TrialRequest& request);
  /// A queued trial is cancelled, a running one ends at its next tick. Returns the state it is in now.
  /// Throws NotFound, or FailedPrecondition when it has already ended.
  std::string stop(const std::string& trial_id);
  /// The stored records, with the live progress of running trials.
  std::vector<TrialRecord> list(std::size_t limit) const;
  std::optional<TrialRecord> get(const std::string& trial_id) const;
  /// An ended trial's report: the store's, or one the store could not take yet (kept until it can).
  std::optional<StoredReport> report(const std::string& trial_id) const;
  /// Trials no longer queued or running, those whose end the store has not taken yet included.
  std::size_t ended_count() const;
  /// Replaces the inference model of a running trial at its next tick (a queued one starts with it).
  /// Throws NotFound (model, trial), FailedPrecondition (ended, frontier, or its model is a memory's),
  /// IncompatibleModel.
  void swap_model(const std::string& trial_id, const std::string& model);
  TrialCounts counts() const;
  int workers() const { return int(workers_.size()); }
  int queue_capacity() const { return config_.queue_capacity; }

  /// Stops taking trials, cancels queued ones, interrupts running ones (their partial reports are stored,
  /// marked interrupted) and joins the workers.
  void shutdown();

 private:
  struct Live;
  void work();
  void run(const std::shared_ptr<Live>& live);
  /// Opens the trial's robot on its host, runs the trial and drops the robot (stopped) before returning.
  explorer::TrialReport run_trial(Live& live, const TrialRecord& record, std::optional<explorer::ModelCheckpoint> model);
  /// Lets other trials take the physical robot `live` held.
  void release_robot(Live& live);
  /// A stored model as a trial takes it. Throws NotFound.
  explorer::ModelCheckpoint checkpoint(const std::string& reference) const;
  void cancel(Live& live, const std::string& why);  ///< a queued trial that will not run; caller holds the mutex or owns it
  void publish_end(const std::string& trial_id, int tick, double t_s, const std::string& reason, const std::string& state);
  /// swap_model(); `memory_version`: the new version of the trial's memory.
  void swap(const std::string& trial_id, const std::string& model, bool memory_version);
  /// A memory's new version: swapped into its inference trials, announced on the MEMORY stream.
  void on_memory_version(const MemoryVersion& version, const std::vector<std::string>& inference_trials);
  /// Stores a trial's end (with its report, if it has one). When the store fails (a full disk, a read-only
  /// file system) the end is kept in memory, served by list(), get() and report(), and stored by the
  /// retrier once the store takes writes again. Never throws.
  void store_end(const TrialRecord& record, std::optional<StoredReport> report);
  /// Writes a trial's end to the store (with its report, if it has one). Throws what the store throws.
  void write_end(const TrialRecord& record, const std::optional<StoredReport>& report);
  /// The retrier's thread: every kStoreRetryPeriod, the ends kept in memory are offered to the store again.
  void retry_unsaved_ends();
  /// Offers every kept end to the store once; returns how many are still kept.
  std::size_t store_unsaved_ends();

  const ServerConfig config_;
  TrialStore& trials_;
  model_store::ModelStore& models_;
  MemoryRegistry& memories_;
  StreamHub& hub_;
  const explorer::RobotHosts& hosts_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Live>> queue_;  ///< waiting for a worker; never while one is idle
  /// Running: a worker has it, or start() gave it to an idle worker that has yet to wake (also in handed_).
  std::map<std::string, std::shared_ptr<Live>> running_;
  std::deque<std::shared_ptr<Live>> handed_;          ///< given to an idle worker by start(), running before the answer leaves
  std::map<std::string, std::string> robots_in_use_;  ///< a physical robot -> the queued or running trial that has it
  bool stopping_ = false;
  std::vector<std::thread> workers_;

  struct UnsavedEnd {
    TrialRecord record;
    std::optional<StoredReport> report;
  };
  /// Taken after mutex_ when both are held. Ends the store could not take, by trial id.
  mutable std::mutex unsaved_mutex_;
  std::condition_variable retry_wake_;
  std::map<std::string, UnsavedEnd> unsaved_;
  bool retrier_stopping_ = false;
  std::thread retrier_;
};

}  // namespace vemx::server
