#pragma once
// Runs trials: a bounded queue and N worker threads, one trial per thread (LibTorch at one thread each).
// A trial's events go to the stream hub; its report goes to the trial store when it ends.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/server/config.hpp"
#include "vemx/server/stream_hub.hpp"
#include "vemx/server/trial_store.hpp"

namespace vemx::server {

struct TrialRequest {
  std::string world;
  std::string condition;
  std::uint64_t seed = 0;
  double minutes = 0.0;                        ///< 0: the server's default
  std::string model;                           ///< tag or id; empty: the condition's default
  std::map<std::string, std::string> options;  ///< dotted trial settings
};

struct TrialCounts {
  std::size_t running = 0;
  std::size_t queued = 0;
};

class TrialManager {
 public:
  /// Trials run on robots `host` provides; it must outlive the manager.
  TrialManager(const ServerConfig& config, TrialStore& trials, model_store::ModelStore& models, StreamHub& hub, explorer::RobotHost& host);
  ~TrialManager();  ///< shuts down if not done yet

  /// Validates and queues a trial; returns its id and its place in the queue (0: a worker takes it at once).
  /// Throws, in the order of PROTOCOL.md §5.2: NotFound (world, model), InvalidArgument (naming the field),
  /// IncompatibleModel, ShuttingDown, QueueFull (vemx/server/errors.hpp).
  std::pair<std::string, std::size_t> start(const TrialRequest& request);
  /// A queued trial is cancelled, a running one ends at its next tick. Returns the state it is in now.
  /// Throws NotFound, or FailedPrecondition when it has already ended.
  std::string stop(const std::string& trial_id);
  /// The stored records, with the live progress of running trials.
  std::vector<TrialRecord> list(std::size_t limit) const;
  std::optional<TrialRecord> get(const std::string& trial_id) const;
  /// Replaces the inference model of a running trial at its next tick (a queued one starts with it).
  /// Throws NotFound (model, trial), FailedPrecondition (ended, or frontier), IncompatibleModel.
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
  /// A stored model as a trial takes it. Throws NotFound.
  explorer::ModelCheckpoint checkpoint(const std::string& reference) const;
  void cancel(Live& live, const std::string& why);  ///< a queued trial that will not run; caller holds the mutex or owns it
  void publish_end(const std::string& trial_id, int tick, double t_s, const std::string& reason, const std::string& state);

  const ServerConfig config_;
  TrialStore& trials_;
  model_store::ModelStore& models_;
  StreamHub& hub_;
  explorer::RobotHost& host_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Live>> queue_;
  std::map<std::string, std::shared_ptr<Live>> running_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace vemx::server
