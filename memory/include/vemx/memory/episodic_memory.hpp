#pragma once
// The paper's episodic memory: a model (the ConvLSTM autoencoder in the paper) scores each clip by the SSIM
// between the clip and its reconstruction. With learning on, twin models as in the paper: a learner with its
// own optimizer trains on every clip, and the inference twin, which scores, receives a copy of the learner's
// weights every copy_every_frames frames.
// Generic over the architecture: the twins are NoveltyModels (a model and its clone()), so any architecture
// of the registry can be the memory (the VAE condition's is a memory without learning). That it falls out
// this way is why it is not ConvLSTM-specific: nothing here needs more than the NoveltyModel interface.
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
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/novelty_score.hpp"
#include "vemx/memory/ssim.hpp"

namespace vemx::memory {

enum class LearnerThread { caller, own };

struct EpisodicMemoryConfig {
  SsimConfig ssim;
  NoveltyScoreConfig score;    ///< how a window of frames becomes its score (novelty_score.hpp)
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

/// What the learner has done so far.
struct LearnerStats {
  std::uint64_t steps = 0;          ///< training steps taken
  std::uint64_t copies = 0;         ///< weight copies published to the inference twin
  std::uint64_t dropped_clips = 0;  ///< LearnerThread::own: clips dropped from a full queue
  double last_loss = 0.0;           ///< the MSE of the last step
};

class EpisodicMemory {
 public:
  /// The memory of `model` (not null): with learning, the model is the learner and the inference twin is
  /// its clone() (and, with a learner thread, a spare clone); without, the model alone scores. Throws
  /// vemx::InvalidArgument naming a config field out of range.
  explicit EpisodicMemory(std::unique_ptr<NoveltyModel> model, EpisodicMemoryConfig config = {});
  ~EpisodicMemory();  ///< stops the learner thread; clips still queued are not learnt
  EpisodicMemory(const EpisodicMemory&) = delete;
  EpisodicMemory& operator=(const EpisodicMemory&) = delete;

  /// The model's architecture, clip and hyperparameters (those of both twins).
  std::string_view architecture() const { return architecture_; }
  const ClipShape& clip_shape() const { return clip_shape_; }
  /// Frames a window holds: what score() and learn() take (the model's clip, or the lagged score's window).
  int window_frames() const { return memory::window_frames(config_.score, clip_shape_.frames); }
  const nlohmann::json& hyperparameters() const { return hyperparameters_; }
  /// Loads weights into both twins (refused, changing nothing, when they do not fit the model). With a
  /// learner thread, waits for its current step and discards queued clips first.
  void load_weights(const std::vector<char>& archive);
  /// Refuses, as load_weights() would, weights that do not fit the model; changes nothing. Safe from any
  /// thread, beside every other call (it checks against the tensors the model was made with).
  void check_weights(const std::vector<char>& archive) const;
  /// Scores a window (window_frames() frames, oldest first) with the inference twin by the configured score
  /// (adopting the newest published weights first). score() and load_weights() belong to one thread, the
  /// robot's; only the learner runs beside them.
  ClipScore score(const Clip& window);
  /// LearnerThread::caller: one learner step on the window's model clip, in this thread; copies the weights
  /// to the inference twin every copy_every_frames calls. Returns the loss. Throws std::logic_error when
  /// learning is off or the learner has its own thread, vemx::InvalidArgument when the window does not fit.
  double learn(const Clip& window);
  /// LearnerThread::own: queues the window's model clip for the learner thread and returns at once. Throws
  /// std::logic_error when learning is off or the learner runs in the caller's thread.
  void learn_async(const Clip& window);
  /// Blocks until the learner thread has learnt every queued clip (a no-op without one).
  void wait_for_learner();
  LearnerStats learner_stats() const;
  /// The clips rehearsal mixes into the learning steps (baseline views: what the memory should keep
  /// knowing). Refused, changing nothing, when a clip does not fit the model. Belongs to the robot's thread.
  void set_rehearsal_clips(std::vector<Clip> clips);
  /// The mean SSIM the learner twin (what learning has made of the memory so far; without learning, the one
  /// model) gives `clips`: forgetting is measured on held-out baseline clips. With a learner thread, waits
  /// for it to finish its queue first.
  double learner_ssim(const std::vector<Clip>& clips);
  /// The learner twin's weights (without learning, the one model's) as a weights archive: what learning has
  /// made of the memory, for whoever keeps it beyond this object. With a learner thread, waits for its queue first.
  std::vector<char> learner_weights();
  /// Frames learnt since the last copy to the inference twin.
  int frames_since_copy() const;
  const EpisodicMemoryConfig& config() const { return config_; }

 private:
  void learn_one(const Clip& clip);  ///< one step, publishing a copy when due; learner's thread only
  void learner_loop();
  void check_clip(const Clip& clip, const char* what, int frames) const;
  /// The model's clip of a window (checked), in the configured feed order.
  Clip model_clip(const Clip& window) const;

  NoveltyModel& learner() { return learner_ ? *learner_ : *inference_; }

  EpisodicMemoryConfig config_;
  std::string architecture_;
  ClipShape clip_shape_;
  nlohmann::json hyperparameters_;
  std::vector<TensorShape> tensors_;         ///< the model's, for check_weights()
  std::unique_ptr<NoveltyModel> inference_;  ///< used by score() only
  std::unique_ptr<NoveltyModel> learner_;    ///< used by the learning thread only; none without learning
  std::unique_ptr<NoveltyModel> spare_;      ///< the learner writes copies here, then publishes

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
