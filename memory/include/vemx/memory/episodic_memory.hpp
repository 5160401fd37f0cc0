#pragma once
// The paper's episodic memory: a ConvLSTM autoencoder scores each clip by the SSIM between the clip and
// its reconstruction. With learning on, twin models as in the paper: a learner with its own optimizer
// trains on every clip, and the inference twin, which scores, receives a copy of the learner's weights
// every copy_every_frames frames. In a simulated trial both run in the caller's thread, one training step
// after each inference pass, so trials stay deterministic.

#include <vector>

#include "vemx/memory/models.hpp"
#include "vemx/memory/ssim.hpp"

namespace vemx::memory {

struct EpisodicMemoryConfig {
  ConvLstmConfig model;
  SsimConfig ssim;
  bool learning = false;        ///< lstm-learning: train during the trial
  int copy_every_frames = 90;   ///< the paper's code: weights to the inference twin every 90 frames
};

struct ClipScore {
  double ssim = 0.0;               ///< mean over the frames
  std::vector<double> frame_ssim;  ///< oldest frame first
  Clip reconstruction;
};

/// SSIM of each frame against its reconstruction, and their mean.
ClipScore score_reconstruction(const Clip& clip, Clip reconstruction, const SsimConfig& ssim);

class EpisodicMemory {
 public:
  explicit EpisodicMemory(EpisodicMemoryConfig config = {}, std::uint64_t seed = 0);

  /// Loads weights into both twins (refused, changing nothing, when they do not fit the model).
  void load_weights(const std::vector<char>& archive);
  /// Scores a clip with the inference twin.
  ClipScore score(const Clip& clip);
  /// One learner step on the clip (learning must be on); copies the weights to the inference twin every
  /// copy_every_frames calls. Returns the loss.
  double learn(const Clip& clip);
  /// Frames learnt since the last copy to the inference twin.
  int frames_since_copy() const { return frames_since_copy_; }
  const EpisodicMemoryConfig& config() const { return config_; }
  const ConvLstmAutoencoder& learner() const { return learner_; }

 private:
  EpisodicMemoryConfig config_;
  ConvLstmAutoencoder inference_;
  ConvLstmAutoencoder learner_;
  int frames_since_copy_ = 0;
};

}  // namespace vemx::memory
