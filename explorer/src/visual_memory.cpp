#include "vemx/explorer/visual_memory.hpp"

#include <stdexcept>

#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"

namespace vemx::explorer {

void validate(const VisualMemoryConfig& config) { fields::check(config, "memory."); }  // every range, from VisualMemoryConfig::fields()

VisualMemory::VisualMemory(const ModelCheckpoint& c, bool learning, const VisualMemoryConfig& config)
    : architecture_(c.architecture), model_id_(c.id), learning_(learning), config_(config), clips_(10) {
  validate(config);
  if (c.architecture == "convlstm") {
    memory::EpisodicMemoryConfig m;
    m.model = memory::convlstm_config_from_json(c.hyperparameters);
    m.ssim = config.ssim;
    m.learning = learning;
    m.copy_every_frames = config.copy_every_frames;
    m.rehearsal_per_step = config.rehearsal_clips > 0 ? config.rehearsal_per_step : 0;
    lstm_ = std::make_unique<memory::EpisodicMemory>(m);
    lstm_->load_weights(c.weights);
    size_ = m.model.size;
    clips_ = memory::ClipBuffer(std::size_t(m.model.frames));
  } else if (c.architecture == "vae") {
    if (learning) throw std::invalid_argument("model: the vae condition does not learn during a trial");
    const memory::VaeConfig v = memory::vae_config_from_json(c.hyperparameters);
    vae_ = std::make_unique<memory::VaeBaseline>(v);
    vae_->load_weights(c.weights);
    size_ = v.size;
    clips_ = memory::ClipBuffer(1);
  } else {
    throw std::invalid_argument("model: architecture '" + c.architecture + "' is neither convlstm nor vae");
  }
}

VisualMemory::~VisualMemory() = default;

std::optional<MemoryScore> VisualMemory::observe(const robot::Image& image, int tick) {
  memory::GreyImage frame = memory::to_grey(image);
  if (frame.width != size_ || frame.height != size_)
    throw std::invalid_argument("camera: " + std::to_string(frame.width) + "x" + std::to_string(frame.height) + " frames, the model takes " +
                                std::to_string(size_) + "x" + std::to_string(size_));
  clips_.push(std::move(frame));
  if (!clips_.full() || tick % config_.score_every_ticks != 0) return std::nullopt;
  const memory::Clip clip = clips_.clip();
  MemoryScore score;
  if (lstm_) {
    memory::ClipScore s = lstm_->score(clip);
    score.ssim = s.ssim;
    score.frame_ssim = std::move(s.frame_ssim);
    score.reconstruction = std::move(s.reconstruction.back());
    if (learning_ && scored_ % config_.learn_every_clips == 0) lstm_->learn(clip);
    ++scored_;
  } else {
    score.reconstruction = vae_->reconstruct(clip.back());
    score.ssim = memory::ssim(clip.back(), score.reconstruction, config_.ssim);
    score.frame_ssim = {score.ssim};
  }
  score.frame = clip.back();
  return score;
}

void VisualMemory::set_rehearsal_clips(std::vector<memory::Clip> clips) {
  if (!learning_) throw std::logic_error("set_rehearsal_clips: this memory does not learn");
  lstm_->set_rehearsal_clips(std::move(clips));
}

double VisualMemory::learner_ssim(const std::vector<memory::Clip>& clips) {
  if (!learning_) throw std::logic_error("learner_ssim: this memory does not learn");
  return lstm_->learner_ssim(clips);
}

void VisualMemory::check(const ModelCheckpoint& c) const {
  if (c.architecture != architecture_)
    throw std::invalid_argument("model: a " + c.architecture + " checkpoint cannot replace this trial's " + architecture_);
  const int size =
      c.architecture == "vae" ? memory::vae_config_from_json(c.hyperparameters).size : memory::convlstm_config_from_json(c.hyperparameters).size;
  if (size != size_)
    throw std::invalid_argument("model: input size " + std::to_string(size) + ", this trial's camera gives " + std::to_string(size_));
  // Into a spare model of this trial's own architecture: every tensor must fit it.
  try {
    if (lstm_)
      memory::ConvLstmAutoencoder(lstm_->config().model).load_weights(c.weights);
    else
      memory::VaeBaseline(vae_->config()).load_weights(c.weights);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("model: ") + e.what());
  }
}

void VisualMemory::load(const ModelCheckpoint& c) {
  check(c);
  if (lstm_) {
    // A learning trial keeps its optimizer; the new weights go into both twins.
    lstm_->load_weights(c.weights);
  } else {
    vae_->load_weights(c.weights);
  }
  model_id_ = c.id;
}

}  // namespace vemx::explorer
