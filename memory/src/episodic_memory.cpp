#include "vemx/memory/episodic_memory.hpp"

#include <stdexcept>
#include <string>

#include "vemx/common/errors.hpp"

namespace vemx::memory {

EpisodicMemory::EpisodicMemory(std::unique_ptr<NoveltyModel> model, EpisodicMemoryConfig config) : config_(config) {
  require(model != nullptr, "model", "an episodic memory needs a model");
  require(config.copy_every_frames >= 1, "copy_every_frames", "must be at least 1");
  require(config.learner_queue >= 1, "learner_queue", "must be at least 1");
  require(config.rehearsal_per_step >= 0, "rehearsal_per_step", "must not be negative");
  validate(config.score, model->frames_per_clip(), "score.");
  architecture_ = std::string(model->architecture());
  clip_shape_ = model->clip_shape();
  hyperparameters_ = model->hyperparameters();
  tensors_ = model->tensors();
  if (!config.learning) {
    inference_ = std::move(model);
    return;
  }
  inference_ = model->clone();
  learner_ = std::move(model);
  if (config.learner_thread == LearnerThread::own) {
    spare_ = learner_->clone();
    learner_thread_ = std::thread([this] { learner_loop(); });
  }
}

EpisodicMemory::~EpisodicMemory() {
  if (!learner_thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  learner_thread_.join();
}

void EpisodicMemory::load_weights(const std::vector<char>& archive) {
  std::unique_lock lock(mutex_);
  queue_.clear();
  wake_.wait(lock, [&] { return !learner_busy_; });
  learner().load_weights(archive);  // validates first; on refusal neither twin has changed
  if (learner_) inference_->copy_weights_from(*learner_);
  spare_published_ = false;
  frames_since_copy_ = 0;
}

void EpisodicMemory::check_weights(const std::vector<char>& archive) const { memory::check_weights(archive, tensors_, architecture_); }

ClipScore EpisodicMemory::score(const Clip& window) {
  {
    std::lock_guard lock(mutex_);
    if (spare_published_) {
      std::swap(inference_, spare_);  // the old inference model becomes the learner's next spare
      spare_published_ = false;
    }
  }
  return score_window(*inference_, window, config_.score, config_.ssim);
}

Clip EpisodicMemory::model_clip(const Clip& window) const {
  check_clip(window, "window", window_frames());
  return memory::model_clip(window, clip_shape_.frames, config_.score.feed_order);
}

double EpisodicMemory::learn(const Clip& window) {
  if (!config_.learning) throw std::logic_error("learn: this memory was configured without learning");
  if (config_.learner_thread != LearnerThread::caller) throw std::logic_error("learn: the learner has its own thread; use learn_async");
  learn_one(model_clip(window));
  std::lock_guard lock(mutex_);
  return stats_.last_loss;
}

void EpisodicMemory::learn_async(const Clip& window) {
  if (!config_.learning) throw std::logic_error("learn_async: this memory was configured without learning");
  if (config_.learner_thread != LearnerThread::own) throw std::logic_error("learn_async: the learner runs in the caller's thread; use learn");
  Clip clip = model_clip(window);  // checked here, where the caller can see the error, not later in the learner's thread
  {
    std::lock_guard lock(mutex_);
    if (int(queue_.size()) >= config_.learner_queue) {
      queue_.pop_front();
      ++stats_.dropped_clips;
    }
    queue_.push_back(std::move(clip));
  }
  wake_.notify_all();
}

void EpisodicMemory::wait_for_learner() {
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [&] { return queue_.empty() && !learner_busy_; });
}

LearnerStats EpisodicMemory::learner_stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

int EpisodicMemory::frames_since_copy() const {
  std::lock_guard lock(mutex_);
  return frames_since_copy_;
}

void EpisodicMemory::check_clip(const Clip& clip, const char* what, int frames) const {
  const ClipShape& s = clip_shape_;
  if (int(clip.size()) != frames) throw InvalidArgument(what, std::to_string(clip.size()) + " frames, the model takes " + std::to_string(frames));
  for (const GreyImage& frame : clip)
    if (frame.width != s.width || frame.height != s.height)
      throw InvalidArgument(what, "a " + std::to_string(frame.width) + "x" + std::to_string(frame.height) + " frame, the model takes " +
                                      std::to_string(s.width) + "x" + std::to_string(s.height));
}

void EpisodicMemory::set_rehearsal_clips(std::vector<Clip> clips) {
  for (const Clip& clip : clips) check_clip(clip, "rehearsal clip", clip_shape_.frames);
  wait_for_learner();  // the learner reads them; the robot's thread queues nothing meanwhile
  std::lock_guard lock(mutex_);
  rehearsal_ = std::move(clips);
  next_rehearsal_ = 0;
}

double EpisodicMemory::learner_ssim(const std::vector<Clip>& clips) {
  require(!clips.empty(), "clips", "none to score");
  for (const Clip& clip : clips) check_clip(clip, "held-out clip", clip_shape_.frames);
  wait_for_learner();
  double sum = 0.0;
  for (const Clip& clip : clips) sum += learner().score(clip, config_.ssim).ssim;
  return sum / double(clips.size());
}

std::vector<char> EpisodicMemory::learner_weights() {
  wait_for_learner();
  return learner().save_weights();
}

void EpisodicMemory::learn_one(const Clip& clip) {
  double loss = 0.0;
  if (config_.rehearsal_per_step > 0 && !rehearsal_.empty()) {
    std::vector<Clip> batch{clip};
    for (int i = 0; i < config_.rehearsal_per_step; ++i) {
      batch.push_back(rehearsal_[next_rehearsal_]);
      next_rehearsal_ = (next_rehearsal_ + 1) % rehearsal_.size();
    }
    loss = learner_->learn(batch);
  } else {
    loss = learner_->learn(std::vector<Clip>(1, clip));
  }
  const bool own_thread = config_.learner_thread == LearnerThread::own;
  {
    std::lock_guard lock(mutex_);
    ++stats_.steps;
    stats_.last_loss = loss;
    if (++frames_since_copy_ < config_.copy_every_frames) return;
    if (own_thread) spare_published_ = false;  // take the spare back before writing into it
  }
  NoveltyModel& target = own_thread ? *spare_ : *inference_;
  target.copy_weights_from(*learner_);
  std::lock_guard lock(mutex_);
  if (own_thread) spare_published_ = true;
  frames_since_copy_ = 0;
  ++stats_.copies;
}

void EpisodicMemory::learner_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
    if (stopping_) return;
    const Clip clip = std::move(queue_.front());
    queue_.pop_front();
    learner_busy_ = true;
    lock.unlock();
    learn_one(clip);  // the clip was validated by learn_async
    lock.lock();
    learner_busy_ = false;
    wake_.notify_all();
  }
}

}  // namespace vemx::memory
