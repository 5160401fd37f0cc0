#pragma once
// The memory's scoring on a thread of its own, for a wall-clock robot: the trial hands over a clip when one
// is due and goes on with its tick; a clip due while the last one is still being scored is skipped, and
// counted, because a real robot never waits for the model. (A lockstep trial scores in its own thread and
// never skips: the simulator waits.)

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "vemx/explorer/visual_memory.hpp"

namespace vemx::explorer {

class AsyncScorer {
 public:
  struct Job {
    memory::Clip clip;
    std::deque<robot::Pose2> camera_poses;  ///< the camera's pose at each frame of the clip, oldest first
  };
  struct Result {
    MemoryScore score;
    std::deque<robot::Pose2> camera_poses;
  };

  explicit AsyncScorer(VisualMemory& memory) : memory_(memory), thread_([this] { loop(); }) {}
  ~AsyncScorer() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  AsyncScorer(const AsyncScorer&) = delete;
  AsyncScorer& operator=(const AsyncScorer&) = delete;

  /// Hands over a clip; false (and nothing happens) while the last one is still being scored.
  bool submit(Job job) {
    {
      std::lock_guard lock(mutex_);
      if (job_ || busy_) return false;
      job_ = std::move(job);
    }
    changed_.notify_all();
    return true;
  }
  /// The score of a clip finished since the last call; rethrows what scoring threw.
  std::optional<Result> take() {
    std::lock_guard lock(mutex_);
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    return std::exchange(result_, std::nullopt);
  }
  /// Waits until no clip is waiting or being scored: then the trial may use the memory itself.
  void wait_idle() {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return !job_ && !busy_; });
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    for (;;) {
      changed_.wait(lock, [&] { return stop_ || job_; });
      if (stop_) return;
      Job job = std::move(*job_);
      job_.reset();
      busy_ = true;
      lock.unlock();
      std::optional<Result> result;
      std::exception_ptr error;
      try {
        result = Result{memory_.score(job.clip), std::move(job.camera_poses)};
      } catch (...) {
        error = std::current_exception();
      }
      lock.lock();
      busy_ = false;
      if (error) error_ = error;
      if (result) result_ = std::move(result);
      changed_.notify_all();
    }
  }

  VisualMemory& memory_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Job> job_;
  bool busy_ = false;
  bool stop_ = false;
  std::optional<Result> result_;
  std::exception_ptr error_;
  std::thread thread_;  // last: it starts once the members above exist
};

}  // namespace vemx::explorer
