#pragma once
// The paper's episodic memory: a ConvLSTM autoencoder scores each clip by the SSIM between the clip and
// its reconstruction. With learning on, twin models as in the paper: a learner with its own optimizer
// trains on every clip, and the inference twin, which scores, receives a copy of the learner's weights
// every copy_every_frames frames.
//  - LearnerThread::caller (simulated trials): one training step per learn() in the caller's thread, so a
//    trial stays deterministic.
//  - LearnerThread::own (a real robot): learn_async() hands the clip to a learner thread and returns at
//    once. The learner copies its weights into a spare model and publishes it; score() adopts the newest
//    published copy by swapping pointers, so inference never waits for a training step or a weight copy.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "vemx/memory/models.hpp"
#include "vemx/memory/ssim.hpp"

namespace vemx::memory {

enum class LearnerThread { caller, own };

struct EpisodicMemoryConfig {
  ConvLstmConfig model;
  SsimConfig ssim;
  bool learning = false;       ///< lstm-learning: train during the trial
  int copy_every_frames = 90;  ///< the paper's code: weights to the inference twin every 90 frames
  LearnerThread learner_thread = LearnerThread::caller;
  /// LearnerThread::own: clips waiting for the learner; when full the oldest is dropped (and counted), so a
  /// slow learner trains on the freshest view instead of falling ever further behind.
  int learner_queue = 4;
  /// Rehearsal against forgetting: each learning step also takes this many of the stored baseline clips
  /// (set_rehearsal_clips, round robin) in the same Adam step. 0: no rehearsal (the paper).
  int rehearsal_per_step = 0;
};

struct ClipScore {
  double ssim = 0.0;               ///< mean over the frames
  std::vector<double> frame_ssim;  ///< oldest frame first
  Clip reconstruction;
};

/// What the learner has done so far.
struct LearnerStats {
  std::uint64_t steps = 0;          ///< training steps taken
  std::uint64_t copies = 0;         ///< weight copies published to the inference twin
  std::uint64_t dropped_clips = 0;  ///< LearnerThread::own: clips dropped from a full queue
  double last_loss = 0.0;           ///< the MSE of the last step
};

/// SSIM of each frame against its reconstruction, and their mean.
ClipScore score_reconstruction(const Clip& clip, Clip reconstruction, const SsimConfig& ssim);

class EpisodicMemory {
 public:
  explicit EpisodicMemory(EpisodicMemoryConfig config = {}, std::uint64_t seed = 0);
  ~EpisodicMemory();  ///< stops the learner thread; clips still queued are not learnt
  EpisodicMemory(const EpisodicMemory&) = delete;
  EpisodicMemory& operator=(const EpisodicMemory&) = delete;

  /// Loads weights into both twins (refused, changing nothing, when they do not fit the model). With a
  /// learner thread, waits for its current step and discards queued clips first.
  void load_weights(const std::vector<char>& archive);
  /// Scores a clip with the inference twin (adopting the newest published weights first). score() and
  /// load_weights() belong to one thread, the robot's; only the learner runs beside them.
  ClipScore score(const Clip& clip);
  /// LearnerThread::caller: one learner step on the clip, in this thread; copies the weights to the
  /// inference twin every copy_every_frames calls. Returns the loss. Throws std::logic_error when learning
  /// is off or the learner has its own thread.
  double learn(const Clip& clip);
  /// LearnerThread::own: queues the clip for the learner thread and returns at once. Throws
  /// std::logic_error when learning is off or the learner runs in the caller's thread.
  void learn_async(Clip clip);
  /// Blocks until the learner thread has learnt every queued clip (a no-op without one).
  void wait_for_learner();
  LearnerStats learner_stats() const;
  /// The clips rehearsal mixes into the learning steps (baseline views: what the memory should keep
  /// knowing). Refused, changing nothing, when a clip does not fit the model. Belongs to the robot's thread.
  void set_rehearsal_clips(std::vector<Clip> clips);
  /// The mean SSIM the learner twin (what learning has made of the memory so far) gives `clips`: forgetting
  /// is measured on held-out baseline clips. With a learner thread, waits for it to finish its queue first.
  double learner_ssim(const std::vector<Clip>& clips);
  /// Frames learnt since the last copy to the inference twin.
  int frames_since_copy() const;
  const EpisodicMemoryConfig& config() const { return config_; }

 private:
  void learn_one(const Clip& clip);  ///< one step, publishing a copy when due; learner's thread only
  void learner_loop();
  void check_clip(const Clip& clip, const char* what) const;

  EpisodicMemoryConfig config_;
  std::unique_ptr<ConvLstmAutoencoder> inference_;  ///< used by score() only
  std::unique_ptr<ConvLstmAutoencoder> learner_;    ///< used by the learning thread only
  std::unique_ptr<ConvLstmAutoencoder> spare_;      ///< the learner writes copies here, then publishes

  mutable std::mutex mutex_;  ///< guards everything below
  std::condition_variable wake_;
  bool spare_published_ = false;  ///< spare_ holds weights newer than inference_'s
  std::deque<Clip> queue_;
  bool learner_busy_ = false;
  bool stopping_ = false;
  int frames_since_copy_ = 0;
  LearnerStats stats_;
  std::vector<Clip> rehearsal_;
  std::size_t next_rehearsal_ = 0;
  std::thread learner_thread_;
};

}  // namespace vemx::memory
