#include "vemx/explorer/visual_memory.hpp"

#include <stdexcept>

#include "vemx/common/errors.hpp"
#include "vemx/memory/novelty_model.hpp"

namespace vemx::explorer {

void validate(const VisualMemoryConfig& config) { fields::check(config, "memory."); }  // every range, from VisualMemoryConfig::fields()

memory::ClipShape clip_shape_of(const ModelCheckpoint& c) { return memory::novelty_models().at(c.architecture).clip_shape(c.hyperparameters); }

namespace {

/// The checkpoint's model, its weights loaded: the registry makes it from its hyperparameters.
std::unique_ptr<memory::EpisodicMemory> make_memory(const ModelCheckpoint& c, bool learning, const VisualMemoryConfig& config) {
  const memory::Architecture& architecture = [&]() -> const memory::Architecture& {
    try {
      return memory::novelty_models().at(c.architecture);
    } catch (const InvalidArgument& e) {  // "'x' is neither convlstm nor vae", from the registry's list
      throw IncompatibleModel("model", "architecture " + e.reason());
    }
  }();
  if (learning && !architecture.learns_online) throw IncompatibleModel("model", "a " + c.architecture + " model does not learn during a trial");
  memory::EpisodicMemoryConfig m;
  m.ssim = config.ssim;
  m.score = config.score;
  m.learning = learning;
  m.copy_every_frames = config.copy_every_frames;
  m.rehearsal_per_step = config.rehearsal_clips > 0 ? config.rehearsal_per_step : 0;
  std::unique_ptr<memory::NoveltyModel> model = architecture.create(c.hyperparameters, 0);
  memory::validate(config.score, model->frames_per_clip(), "memory.score.");  // named as the trial setting
  auto memory = std::make_unique<memory::EpisodicMemory>(std::move(model), m);
  memory->load_weights(c.weights);
  return memory;
}

/// A threshold is used only with the score it was derived under (the lagged score of a turning robot runs
/// far lower than the reconstruction score of the same views).
void check_threshold_score(const ModelCheckpoint& c, const VisualMemoryConfig& config) {
  if (!config.checkpoint_threshold || !c.novelty_threshold) return;
  memory::NoveltyScoreConfig derived_under;  // null: the reconstruction score
  try {
    if (!c.novelty_threshold_score.is_null()) derived_under = memory::score_from_json(c.novelty_threshold_score);
  } catch (const InvalidArgument& e) {
    throw IncompatibleModel("model", std::string("the manifest's novelty_threshold.") + e.what());
  }
  if (derived_under == config.score) return;
  throw IncompatibleModel("memory.score", "the checkpoint's novelty_threshold was derived under the score " + memory::describe(derived_under) +
                                              ", this trial scores " + memory::describe(config.score) +
                                              ": derive one for this score (vemx-memory threshold --write), or set curiosity.ssim_threshold");
}

/// A frame size as messages give it: "64" when square, "64x48" otherwise.
std::string size_text(const memory::ClipShape& s) {
  return s.width == s.height ? std::to_string(s.width) : std::to_string(s.width) + "x" + std::to_string(s.height);
}

}  // namespace

VisualMemory::VisualMemory(const ModelCheckpoint& c, bool learning, const VisualMemoryConfig& config)
    : model_id_(c.id),
      learning_(learning),
      config_((validate(config), check_threshold_score(c, config), config)),
      memory_(make_memory(c, learning, config)),
      clips_(std::size_t(memory_->window_frames())) {}

VisualMemory::~VisualMemory() = default;

std::optional<MemoryScore> VisualMemory::observe(const robot::Image& image, int tick) {
  const std::optional<memory::Clip> clip = push(image, tick);
  if (!clip) return std::nullopt;
  return score(*clip);
}

std::optional<memory::Clip> VisualMemory::push(const robot::Image& image, int tick) {
  memory::GreyImage frame = memory::to_grey(image);
  const memory::ClipShape& shape = memory_->clip_shape();
  if (frame.width != shape.width || frame.height != shape.height)
    throw InvalidArgument("camera", std::to_string(frame.width) + "x" + std::to_string(frame.height) + " frames, the model takes " +
                                        std::to_string(shape.width) + "x" + std::to_string(shape.height));
  clips_.push(std::move(frame));
  if (!clips_.full() || tick % config_.score_every_ticks != 0) return std::nullopt;
  return clips_.clip();
}

MemoryScore VisualMemory::score(const memory::Clip& window) {
  memory::ClipScore s = memory_->score(window);
  MemoryScore score;
  score.ssim = s.ssim;
  score.frame_ssim = std::move(s.frame_ssim);
  score.frame_columns = std::move(s.frame_columns);
  score.reconstruction = std::move(s.reconstruction.back());
  score.frame = memory::compared_frame(window, config_.score);
  if (learning_) {
    if (scored_ % config_.learn_every_clips == 0) memory_->learn(window);
    ++scored_;
  }
  return score;
}

void VisualMemory::set_rehearsal_clips(std::vector<memory::Clip> clips) {
  if (!learning_) throw std::logic_error("set_rehearsal_clips: this memory does not learn");
  memory_->set_rehearsal_clips(std::move(clips));
}

double VisualMemory::learner_ssim(const std::vector<memory::Clip>& clips) {
  if (!learning_) throw std::logic_error("learner_ssim: this memory does not learn");
  return memory_->learner_ssim(clips);
}

std::vector<char> VisualMemory::learner_weights() {
  if (!learning_) throw std::logic_error("learner_weights: this memory does not learn");
  return memory_->learner_weights();
}

std::uint64_t VisualMemory::learning_steps() const { return memory_->learner_stats().steps; }

void VisualMemory::check(const ModelCheckpoint& c) const {
  const std::string_view architecture = memory_->architecture();
  if (c.architecture != architecture)
    throw IncompatibleModel("model", "a " + c.architecture + " checkpoint cannot replace this trial's " + std::string(architecture));
  memory::ClipShape shape;
  try {
    shape = clip_shape_of(c);
  } catch (const InvalidArgument& e) {  // a hyperparameter of the wrong type: "hyperparameters.size: wrong type"
    throw IncompatibleModel(e.field(), e.reason());
  }
  check_threshold_score(c, config_);
  const memory::ClipShape& current = memory_->clip_shape();
  if (shape.width != current.width || shape.height != current.height)
    throw IncompatibleModel("model", "input size " + size_text(shape) + ", this trial's camera gives " + size_text(current));
  // Against this trial's own model: every tensor must fit it.
  try {
    memory_->check_weights(c.weights);
  } catch (const InvalidArgument& e) {
    throw IncompatibleModel("model", e.what());
  }
}

void VisualMemory::load(const ModelCheckpoint& c) {
  check(c);
  // A learning trial keeps its optimizer; the new weights go into both twins.
  memory_->load_weights(c.weights);
  model_id_ = c.id;
}

}  // namespace vemx::explorer
