#include "vemx/memory/episodic_memory.hpp"

#include <stdexcept>

namespace vemx::memory {

ClipScore score_reconstruction(const Clip& clip, Clip reconstruction, const SsimConfig& config) {
  ClipScore score;
  for (std::size_t i = 0; i < clip.size(); ++i) score.frame_ssim.push_back(ssim(clip[i], reconstruction[i], config));
  double sum = 0.0;
  for (double s : score.frame_ssim) sum += s;
  score.ssim = clip.empty() ? 0.0 : sum / double(clip.size());
  score.reconstruction = std::move(reconstruction);
  return score;
}

EpisodicMemory::EpisodicMemory(EpisodicMemoryConfig config, std::uint64_t seed)
    : config_(config), inference_(config.model, seed), learner_(config.model, seed) {
  if (config.copy_every_frames < 1) throw std::invalid_argument("copy_every_frames: must be at least 1");
  inference_.copy_weights_from(learner_);
}

void EpisodicMemory::load_weights(const std::vector<char>& archive) {
  learner_.load_weights(archive);  // validates first; on refusal neither twin has changed
  inference_.copy_weights_from(learner_);
  frames_since_copy_ = 0;
}

ClipScore EpisodicMemory::score(const Clip& clip) { return score_reconstruction(clip, inference_.reconstruct(clip), config_.ssim); }

double EpisodicMemory::learn(const Clip& clip) {
  if (!config_.learning) throw std::logic_error("learn: this memory was configured without learning");
  const double loss = learner_.train_step(clip);
  if (++frames_since_copy_ >= config_.copy_every_frames) {
    inference_.copy_weights_from(learner_);
    frames_since_copy_ = 0;
  }
  return loss;
}

}  // namespace vemx::memory
