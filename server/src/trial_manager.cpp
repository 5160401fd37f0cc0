#include "vemx/server/trial_manager.hpp"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <utility>

#include "trial_observers.hpp"
#include "trial_run.hpp"
#include "vemx/common/clock.hpp"
#include "vemx/common/conditions.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/explorer/rooms_file.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/trial_request.hpp"
#include "vemx/server/errors.hpp"
#include "wire_mapping.hpp"

namespace vemx::server {

namespace {

constexpr std::size_t kMaxRoomsFileBytes = 1u << 20;

/// A queued trial keeps its checkpoint's id, architecture and settings but not its weights (up to
/// queue_capacity trials wait, each with a model of megabytes): a worker reads them from the store, which the id
/// names byte for byte, when it takes the trial.
void drop_weights(explorer::ModelCheckpoint& c) { std::vector<char>().swap(c.weights); }

}  // namespace

struct TrialManager::ManagedTrial {
  TrialRecord record;  // guarded by the manager's mutex
  explorer::TrialConfig config;
  std::optional<explorer::ModelCheckpoint> model;         // the curiosity conditions' checkpoint (no weights while queued)
  std::optional<explorer::ModelCheckpoint> pending_swap;  // asked for between a worker taking it and the trial existing
  explorer::Trial* trial = nullptr;                       // guarded by the manager's mutex; set while it runs
  /// Guarded by the manager's mutex: its run has returned (its end is about to be stored and announced), so
  /// it takes no more stops or swaps, although a worker still holds it.
  bool ended = false;
  explorer::Trial::StopReason pending_stop = explorer::Trial::StopReason::none;
  std::string exclusive_robot;  // the physical robot it holds (RobotHost::exclusive_robot); empty for none
  std::string memory;           // the server memory it is attached to; empty for none
  ProgressCounts progress;      // while it runs: its TrialProgress's counts
};

TrialManager::TrialManager(const ServerConfig& config, TrialStore& trials, model_store::ModelStore& models, MemoryRegistry& memories, StreamHub& hub,
                           const explorer::RobotHosts& hosts)
    : config_(config), trials_(trials), models_(models), memories_(memories), hub_(hub), hosts_(hosts), ends_(trials) {
  memories_.set_version_listener([this](const MemoryVersion& v, const std::vector<std::string>& inference) { on_memory_version(v, inference); });
  const int n = resolved_workers(config);
  for (int i = 0; i < n; ++i) workers_.emplace_back([this] { work(); });
}

TrialManager::~TrialManager() { shutdown(); }

std::pair<std::string, std::size_t> TrialManager::start(const TrialRequest& request) {
  auto live = std::make_shared<ManagedTrial>();
  // The robot: a kind this server drives (FailedPrecondition otherwise); the world: one its host offers.
  const explorer::TrialRequest& asked = request.trial;
  explorer::RobotHost& host = hosts_.get(asked.robot.kind);
  host.check_world(asked.world);
  std::optional<MemoryInfo> memory;
  // PROTOCOL.md §5.2 steps 4b-5, between the settings and their ranges: the robot, then the model or memory.
  auto check_robot_and_model = [&](explorer::TrialConfig& tc) {
    if (!request.rooms_yaml.empty()) {
      if (request.rooms_yaml.size() > kMaxRoomsFileBytes)
        throw InvalidArgument("rooms_yaml", "a rooms file of " + std::to_string(request.rooms_yaml.size()) + " bytes, more than 1 MiB");
      tc.robot.rooms = explorer::parse_rooms_file(request.rooms_yaml);
    }
    host.check_target(tc.robot);
    const std::string architecture = explorer::model_architecture(tc, !request.model.empty());
    if (!request.memory.empty()) memory = memories_.attachable(request.memory, asked.condition, !request.model.empty(), architecture);
    if (architecture.empty()) return;
    // The memory's current version, the model asked for, or the condition's role tag.
    live->model = checkpoint(memory ? memory->current.model_id : request.model.empty() ? explorer::role_tag(architecture) : request.model);
    explorer::check_model(tc, *live->model);
  };
  const explorer::TrialLimits limits{config_.default_minutes, config_.max_minutes, "options."};
  const explorer::TrialConfig tc = explorer::resolve_trial(config_.trial, asked, limits, check_robot_and_model);
  const double minutes = explorer::requested_minutes(asked, limits);
  nlohmann::json options = nlohmann::json::object();
  for (const auto& [name, value] : asked.settings) options[name] = value;
  live->config = tc;
  live->exclusive_robot = host.exclusive_robot(tc);

  TrialRecord& r = live->record;
  r.state = "queued";
  r.world = tc.world;
  r.condition = explorer::to_string(tc.condition);
  r.seed = tc.seed;
  r.minutes = minutes;
  r.model_id = live->model ? live->model->id : "";
  r.options_json = options.dump();
  r.robot = live->exclusive_robot.empty() ? asked.robot.kind : live->exclusive_robot;
  r.created_utc = utc_now();
  r.memory = request.memory;
  live->memory = request.memory;
  const bool learning = tc.condition == explorer::Condition::lstm_learning;

  std::lock_guard lock(mutex_);
  if (!live->exclusive_robot.empty())
    if (const auto taken = robots_in_use_.find(live->exclusive_robot); taken != robots_in_use_.end())
      throw FailedPrecondition("robot: " + live->exclusive_robot + " is taken by trial " + taken->second +
                               " (one trial at a time per robot; stop it first)");
  // Every attachment is made under this mutex, so the check holds until attach() below.
  if (memory && learning) memories_.require_no_learner(memory->name);
  if (stopping_) throw ShuttingDown("the server is stopping");
  // A worker whose trial has ended is only storing that end: it takes a handed trial next, so it counts as
  // idle. A client that saw the end and starts the next trial at once gets queue_position 0 (§5.2).
  std::size_t busy = 0;
  for (const auto& [id, running] : running_) busy += running->ended ? 0 : 1;
  const std::size_t idle = workers_.size() > busy ? workers_.size() - busy : 0;
  if (queue_.size() >= idle + std::size_t(config_.queue_capacity))
    throw QueueFull("queue: " + std::to_string(config_.queue_capacity) + " trials already wait for a worker");
  // A worker is idle: the trial is running before the answer leaves (queue_position 0, PROTOCOL.md §5.2),
  // so a StopTrial right after it stops it with its report rather than cancelling it.
  const bool at_once = idle > queue_.size();  // the queued ones go first
  if (at_once) r.state = "running";
  r.id = trials_.insert(r);
  if (memory) {
    try {
      const MemoryVersion current = memories_.attach(memory->name, r.id, learning);
      if (current.model_id != live->model->id) {  // a new version came since it was read: start with that one
        live->model = checkpoint(current.model_id);
        r.model_id = current.model_id;
        trials_.update(r);
      }
    } catch (const std::exception& e) {  // deleted meanwhile: the trial never runs
      cancel(*live, e.what());
      throw;
    }
  }
  if (!live->exclusive_robot.empty()) robots_in_use_[live->exclusive_robot] = r.id;
  if (live->model) drop_weights(*live->model);
  if (at_once) {
    running_[r.id] = live;
    handed_.push_back(live);
  } else {
    queue_.push_back(live);
  }
  wake_.notify_one();
  spdlog::info("trial {} {}: {} {} seed {} {:.1f} min", r.id, at_once ? "started" : "queued", r.world, r.condition, r.seed, minutes);
  return {r.id, at_once ? 0 : queue_.size()};
}

std::string TrialManager::stop(const std::string& trial_id) {
  std::unique_lock lock(mutex_);
  if (auto it = running_.find(trial_id); it != running_.end()) {
    if (it->second->ended) throw FailedPrecondition("trial_id: trial " + trial_id + " has already ended");
    if (it->second->trial)
      it->second->trial->request_stop();
    else
      it->second->pending_stop = explorer::Trial::StopReason::stopped;
    return "running";
  }
  const auto queued = std::find_if(queue_.begin(), queue_.end(), [&](const auto& l) { return l->record.id == trial_id; });
  if (queued != queue_.end()) {
    const std::shared_ptr<ManagedTrial> live = *queued;
    queue_.erase(queued);
    robots_in_use_.erase(live->exclusive_robot);
    cancel(*live, "");
    lock.unlock();
    publish_end(hub_, trial_id, 0, 0.0, "cancelled", "cancelled");
    return "cancelled";
  }
  lock.unlock();
  const auto ended = get(trial_id);
  if (!ended) throw NotFound("trial_id", "no trial '" + trial_id + "'");
  throw FailedPrecondition("trial_id: trial " + trial_id + " has already ended (" + ended->state + ")");
}

std::vector<TrialRecord> TrialManager::list(std::size_t limit) const {
  std::vector<TrialRecord> records = trials_.list(limit);
  std::lock_guard lock(mutex_);
  for (TrialRecord& r : records) {
    if (auto kept = ends_.kept_record(r.id)) {
      kept->recording_bytes = r.recording_bytes;  // the file's, not the kept record's
      r = std::move(*kept);
      continue;
    }
    if (const auto it = running_.find(r.id); it != running_.end()) it->second->progress.copy_to(r);
  }
  return records;
}

std::optional<TrialRecord> TrialManager::get(const std::string& trial_id) const {
  auto record = trials_.get(trial_id);
  if (!record) return record;
  std::lock_guard lock(mutex_);
  if (auto kept = ends_.kept_record(trial_id)) {
    kept->recording_bytes = record->recording_bytes;  // the file's, not the kept record's
    record = std::move(kept);
  } else if (const auto it = running_.find(trial_id); it != running_.end()) {
    it->second->progress.copy_to(*record);
  }
  return record;
}

std::optional<StoredReport> TrialManager::report(const std::string& trial_id) const {
  if (auto kept = ends_.kept(trial_id)) return std::move(kept->report);
  return trials_.report(trial_id);
}

std::size_t TrialManager::ended_count() const {
  return trials_.count_ended() + ends_.kept_count();  // the kept ends' stored rows still read queued or running
}

void TrialManager::swap_model(const std::string& trial_id, const std::string& model) { swap(trial_id, model, false); }

void TrialManager::swap(const std::string& trial_id, const std::string& model, bool memory_version) {
  explorer::ModelCheckpoint replacement = checkpoint(model);
  std::lock_guard lock(mutex_);
  std::shared_ptr<ManagedTrial> live;
  bool taken = false;  // by a worker: the trial runs, or is about to
  if (const auto it = running_.find(trial_id); it != running_.end() && !it->second->ended) live = it->second, taken = true;
  for (const auto& q : queue_)
    if (q->record.id == trial_id) live = q;
  if (!live) {
    if (!trials_.get(trial_id)) throw NotFound("trial_id", "no trial '" + trial_id + "'");
    throw FailedPrecondition("trial_id: trial " + trial_id + " has already ended");
  }
  if (!live->model) throw FailedPrecondition("trial_id: trial " + trial_id + " runs the frontier condition, which has no model to swap");
  if (!memory_version && !live->memory.empty())
    throw FailedPrecondition("trial_id: trial " + trial_id + "'s model is memory '" + live->memory + "''s (reset the memory instead)");
  if (replacement.architecture != live->model->architecture)
    throw IncompatibleModel("model", "a " + replacement.architecture + " model cannot replace trial " + trial_id + "'s " + live->model->architecture);
  if (live->trial) {
    try {
      live->trial->swap_model(std::move(replacement));  // takes effect at its next tick
    } catch (const InvalidArgument& e) {                // another input size or tensor shapes: "model: reason"
      throw IncompatibleModel(e.field(), e.reason());
    }
  } else {
    explorer::check_model(live->config, replacement);
    if (taken) {
      live->pending_swap = std::move(replacement);  // handed to the trial as soon as it exists
    } else {                                        // still queued: it starts with this model, once the store has it
      TrialRecord swapped = live->record;
      swapped.model_id = replacement.id;
      trials_.update(swapped);
      live->record = std::move(swapped);
      drop_weights(replacement);
      live->model = std::move(replacement);
    }
  }
  spdlog::info("trial {}: model {} swapped in", trial_id, model.substr(0, 12));
}

explorer::ModelCheckpoint TrialManager::checkpoint(const std::string& reference) const {
  try {
    const model_store::Manifest m = models_.manifest(reference);
    return explorer::checkpoint_of(m, models_.weights(m.id));
  } catch (const model_store::StoreError& e) {
    throw NotFound("model", e.what());
  }
}

TrialCounts TrialManager::counts() const {
  std::lock_guard lock(mutex_);
  return {running_.size(), queue_.size()};
}

void TrialManager::work() {
  std::shared_ptr<ManagedTrial> live;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      if (live) {                         // the last trial is done (its robot released in run()); the next queued one is taken
        running_.erase(live->record.id);  // without letting go of the lock, so no idle worker is seen while a trial waits
        live.reset();
      }
      wake_.wait(lock, [&] { return stopping_ || !handed_.empty() || !queue_.empty(); });
      if (!handed_.empty()) {  // running already (even when stopping: it ends interrupted, with its report)
        live = handed_.front();
        handed_.pop_front();
      } else if (stopping_) {
        return;
      } else {
        live = queue_.front();
        queue_.pop_front();
        live->record.state = "running";
        running_[live->record.id] = live;
      }
    }
    run(live);
  }
}

void TrialManager::release_robot(ManagedTrial& live) {
  std::lock_guard lock(mutex_);
  if (const auto it = robots_in_use_.find(live.exclusive_robot); it != robots_in_use_.end() && it->second == live.record.id) robots_in_use_.erase(it);
}

void TrialManager::run(const std::shared_ptr<ManagedTrial>& live) {
  TrialRecord record;
  {
    std::lock_guard lock(mutex_);
    record = live->record;
  }
  try {
    trials_.update(record);
  } catch (const std::exception& e) {  // it runs all the same: its end is kept until the store takes it
    spdlog::error("trial {}: cannot store that it runs: {}", record.id, e.what());
  }
  std::optional<StoredReport> stored;
  try {
    std::optional<explorer::ModelCheckpoint> model;
    {
      std::lock_guard lock(mutex_);
      model = live->model;
    }
    if (model && model->weights.empty()) model->weights = models_.weights(model->id);  // dropped while it was queued
    const auto started = [&](explorer::Trial& trial) {
      std::lock_guard lock(mutex_);
      live->trial = &trial;
      if (live->pending_stop != explorer::Trial::StopReason::none) trial.request_stop(live->pending_stop);
      if (live->pending_swap) trial.swap_model(*std::exchange(live->pending_swap, std::nullopt));  // checked when asked for
    };
    const auto ended = [&] {
      std::lock_guard lock(mutex_);
      live->trial = nullptr;
      live->ended = true;
    };
    explorer::TrialReport report = run_server_trial({trials_, memories_, hub_}, hosts_.get(live->config.robot.kind), live->config, record,
                                                    std::move(model), live->memory, live->progress, started, ended);
    release_robot(*live);  // its robot has been stopped and dropped: another trial may take it
    const auto& s = report.summary;
    record = ended_record(std::move(record), s);
    stored = explorer::report_files(report);  // as vemx-explore writes them
    spdlog::info("trial {} {}: {} rooms ({} anomalous) in {:.0f} s of robot time, {:.1f} s wall", record.id, record.state, s.rooms_explored,
                 s.anomaly_rooms_explored, s.sim_time_s, s.wall_time_s);
  } catch (const std::exception& e) {
    release_robot(*live);
    spdlog::error("trial {} failed: {}", record.id, e.what());
    record = failed_record(std::move(record), e.what(), live->progress);
  }
  ends_.store(record, std::move(stored));
  if (!live->memory.empty()) memories_.detach(live->memory, record.id);  // its last version is committed: the next learner may start
  {
    std::lock_guard lock(mutex_);
    live->record = record;
  }
  publish_end(hub_, record.id, live->progress.tick.load(), record.sim_time_s, record.end_reason, record.state);
}

void TrialManager::on_memory_version(const MemoryVersion& version, const std::vector<std::string>& inference_trials) {
  for (const std::string& trial_id : inference_trials) {
    try {
      swap(trial_id, version.model_id, true);
    } catch (const std::exception& e) {  // it has just ended
      spdlog::info("memory {} version {}: not swapped into trial {}: {}", version.memory, version.version, trial_id, e.what());
    }
  }
  wire::TrialEvent event;
  fill(*event.mutable_memory_version(), version);
  hub_.publish_memory(version.memory, version.trial_id, std::move(event));
}

void TrialManager::cancel(ManagedTrial& live, const std::string& why) {
  if (!live.memory.empty()) memories_.detach(live.memory, live.record.id);
  live.record.state = "cancelled";
  live.record.end_reason = "cancelled";
  live.record.error = why;
  live.record.finished_utc = utc_now();
  ends_.store(live.record, std::nullopt);
}

void TrialManager::shutdown() {
  std::deque<std::shared_ptr<ManagedTrial>> cancelled;
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    cancelled.swap(queue_);
    for (const auto& live : cancelled) robots_in_use_.erase(live->exclusive_robot);
    for (auto& [id, live] : running_) {
      if (live->trial)
        live->trial->request_stop(explorer::Trial::StopReason::interrupted);
      else
        live->pending_stop = explorer::Trial::StopReason::interrupted;
    }
  }
  wake_.notify_all();
  for (auto& live : cancelled) {
    cancel(*live, "the server stopped before it started");
    publish_end(hub_, live->record.id, 0, 0.0, "cancelled", "cancelled");
  }
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  ends_.stop();
}

}  // namespace vemx::server
