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
#include "vemx/explorer/trial_request.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/server/config.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_ends.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

/// A StartTrial as the trial manager takes it: the trial itself, as every front door asks for one
/// (explorer::resolve_trial resolves it), and what only a server's trial has.
struct TrialRequest {
  explorer::TrialRequest trial;  ///< world, condition, seed, minutes (0: the server's default), options, robot
  std::string model;             ///< tag or id; empty: the condition's default
  std::string rooms_yaml;        ///< ros2: a rooms file's text; empty: no rooms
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
  struct ManagedTrial;
  void work();
  void run(const std::shared_ptr<ManagedTrial>& live);
  /// Lets other trials take the physical robot `live` held.
  void release_robot(ManagedTrial& live);
  /// A stored model as a trial takes it. Throws NotFound.
  explorer::ModelCheckpoint checkpoint(const std::string& reference) const;
  void cancel(ManagedTrial& live, const std::string& why);  ///< a queued trial that will not run; caller holds the mutex or owns it
  /// swap_model(); `memory_version`: the new version of the trial's memory.
  void swap(const std::string& trial_id, const std::string& model, bool memory_version);
  /// A memory's new version: swapped into its inference trials, announced on the MEMORY stream.
  void on_memory_version(const MemoryVersion& version, const std::vector<std::string>& inference_trials);

  const ServerConfig config_;
  TrialStore& trials_;
  model_store::ModelStore& models_;
  MemoryRegistry& memories_;
  StreamHub& hub_;
  const explorer::RobotHosts& hosts_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<ManagedTrial>> queue_;  ///< waiting for a worker; never while one is idle, but for one storing its last end
  /// Running: a worker has it, or start() gave it to an idle worker that has yet to wake (also in handed_).
  std::map<std::string, std::shared_ptr<ManagedTrial>> running_;
  std::deque<std::shared_ptr<ManagedTrial>> handed_;  ///< given to an idle worker by start(), running before the answer leaves
  std::map<std::string, std::string> robots_in_use_;  ///< a physical robot -> the queued or running trial that has it
  bool stopping_ = false;
  std::vector<std::thread> workers_;

  TrialEnds ends_;  ///< ends go to the store through it; those the store could not take yet are kept there
};

}  // namespace vemx::server
