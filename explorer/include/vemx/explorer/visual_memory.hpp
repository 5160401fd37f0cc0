#pragma once
// The curiosity conditions' view of the episodic memory: camera frames in, SSIM out. The model is any
// architecture of memory's registry (memory::novelty_models()), through the NoveltyModel interface:
//  - lstm-inference: the baseline ConvLSTM scores every 10-frame clip, frozen.
//  - lstm-learning: the same, and its learner twin trains on each clip (weights copied to the inference
//    twin every copy_every_frames clips), in the trial's thread so trials stay deterministic.
//  - vae: the paper code's CVAE baseline scores the newest frame alone (its clip is one frame).
// The weights can be replaced while a trial runs (the server's hot swap).

#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx/fields/fields.hpp"
#include "vemx/memory/clip_buffer.hpp"
#include "vemx/memory/episodic_memory.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::explorer {

/// A checkpoint as a trial needs it (the server reads it from its model store).
struct ModelCheckpoint {
  std::string id;            ///< sha256 of the weights
  std::string architecture;  ///< an architecture of memory's registry: "convlstm", "vae"
  nlohmann::json hyperparameters;
  std::vector<char> weights;
  /// The curiosity threshold derived from the model's own held-out SSIM (its manifest's novelty_threshold);
  /// none for a checkpoint made before thresholds were.
  std::optional<double> novelty_threshold;
  /// The novelty score that threshold was derived under (memory::to_json of a NoveltyScoreConfig, as the
  /// manifest records it); null: the reconstruction score, what every threshold before scores had.
  nlohmann::json novelty_threshold_score;
};

struct VisualMemoryConfig {
  memory::SsimConfig ssim;           ///< gaussian mode (DESIGN.md)
  memory::NoveltyScoreConfig score;  ///< how a window of frames becomes the novelty signal (memory/novelty_score.hpp)
  int copy_every_frames = 90;        ///< lstm-learning: the paper's code copied the learner's weights every 90 frames
  /// Clips scored every this many ticks (1: every tick, 10 Hz of robot time; the paper's inference ran at
  /// 10.5 Hz). 2 (5 Hz) halves the model's cost and chose rooms as well on the tuning seeds 101-110.
  int score_every_ticks = 2;
  /// lstm-learning: a training step after every this many scored clips (1: after each inference pass, as
  /// the paper's code; the paper's hardware managed inference at 10.5 Hz and learning at 1.6 Hz, about 6:
  /// the default, so the learner changes as fast per scored clip as the paper's did).
  int learn_every_clips = 6;
  /// lstm-learning: held-out baseline clips (empty-world views) the learner scores at the start and each time
  /// the robot leaves a room, to measure forgetting (the paper's Figure 9). 0: not measured.
  int forgetting_clips = 20;
  /// lstm-learning: stored baseline clips rehearsed against forgetting (0: no rehearsal, the paper)...
  int rehearsal_clips = 0;
  /// ...and how many of them each learning step mixes in with the clip it learns.
  int rehearsal_per_step = 1;
  /// The curiosity threshold is the checkpoint's own (memory/novelty_threshold.hpp: its held-out SSIM's mean
  /// - 2.5 std), where its manifest has one, rather than curiosity.ssim_threshold: the ConvLSTM's familiar
  /// views score 0.96, the VAE's 0.81, and one threshold cannot suit both. Setting curiosity.ssim_threshold
  /// turns this off.
  bool checkpoint_threshold = true;
  /// lstm-learning on a memory the server keeps: the learner's weights become a new version of it every this
  /// many learning steps (and at the trial's end). 300 steps is about 6 minutes of robot time with the
  /// defaults (a step per 6 clips scored at 5 Hz), so a 12-minute trial commits twice before its end.
  int commit_every_steps = 300;

  /// The settable fields (DESIGN.md §5), under "memory." in a trial's settings.
  static constexpr auto fields() {
    using S = VisualMemoryConfig;
    using namespace vemx::fields;
    return std::tuple{
        section("ssim", &S::ssim, "the SSIM"),
        section("score", &S::score, "how a window of frames becomes the novelty signal"),
        number("copy_every_frames", &S::copy_every_frames, "", at_least(1),
               "lstm-learning: training steps between weight copies to the scoring twin"),
        number("score_every_ticks", &S::score_every_ticks, "", at_least(1), "a clip is scored on every this many ticks"),
        number("learn_every_clips", &S::learn_every_clips, "", at_least(1), "lstm-learning: a training step after every this many scored clips"),
        number("forgetting_clips", &S::forgetting_clips, "", closed(0, 1000), "lstm-learning: held-out clips that measure forgetting; 0: none"),
        number("rehearsal_clips", &S::rehearsal_clips, "", closed(0, 10000), "lstm-learning: baseline clips rehearsed; 0: no rehearsal (the paper)"),
        number("rehearsal_per_step", &S::rehearsal_per_step, "", closed(1, 16), "rehearsal clips mixed into each learning step"),
        number("commit_every_steps", &S::commit_every_steps, "", at_least(1),
               "lstm-learning on a server's memory: learning steps between versions committed (and one at the end)"),
        flag("checkpoint_threshold", &S::checkpoint_threshold,
             "the curiosity threshold is the checkpoint's own (its manifest's), not curiosity.ssim_threshold; setting that turns this off"),
    };
  }
};

/// Checks every field's range (VisualMemoryConfig::fields()); throws vemx::InvalidArgument naming the field
/// as a trial setting ("memory.score_every_ticks: must be at least 1"). The score's rules that depend on the
/// model's clip are checked with the model (VisualMemory's constructor).
void validate(const VisualMemoryConfig& config);

/// The clips the checkpoint's model takes, read from its hyperparameters by its architecture (the camera a
/// trial needs). Throws vemx::InvalidArgument for an unknown architecture or a hyperparameter of the wrong type.
memory::ClipShape clip_shape_of(const ModelCheckpoint& checkpoint);

/// Views of the world the memory was trained on, for lstm-learning: a held-out set that measures
/// forgetting and a rehearsal set that counters it. The trial's host makes them (a simulator drive).
struct BaselineClips {
  std::vector<memory::Clip> held_out;
  std::vector<memory::Clip> rehearsal;
};

struct MemoryScore {
  double ssim = 0.0;
  std::vector<double> frame_ssim;                  ///< oldest frame first (one entry for the VAE)
  std::vector<std::vector<double>> frame_columns;  ///< per frame, the SSIM down each column (memory::ClipScore)
  memory::GreyImage frame;                         ///< the frame the score compared (the newest for the reconstruction
  memory::GreyImage reconstruction;                ///< score) and the reconstruction it was compared with
};

class VisualMemory {
 public:
  /// Throws vemx::InvalidArgument naming the field when the config or the checkpoint's hyperparameters are
  /// refused, vemx::IncompatibleModel when the checkpoint's architecture is unknown, does not learn online
  /// and `learning` is asked for, its weights do not fit, or its threshold, to be used
  /// (checkpoint_threshold), was derived under another score than config.score.
  VisualMemory(const ModelCheckpoint& checkpoint, bool learning, const VisualMemoryConfig& config);
  ~VisualMemory();

  /// The clip the model takes (frames, and the camera's width and height).
  const memory::ClipShape& clip_shape() const { return memory_->clip_shape(); }
  /// Frames of a window, what push() returns and score() takes (the model's clip, or the lagged score's window).
  int window_frames() const { return memory_->window_frames(); }
  const std::string& model_id() const { return model_id_; }
  /// Takes the tick's camera frame; returns a score when one is due (once the clip is full). Throws
  /// vemx::InvalidArgument("camera", ...) for a frame of another size than the model takes.
  std::optional<MemoryScore> observe(const robot::Image& image, int tick);
  /// observe() in two halves, for a trial that scores on a thread of its own: push() takes the frame (cheap;
  /// throws as observe()) and returns the clip when a score is due; score() scores it (and, learning, learns
  /// from it) — the slow half. One thread at a time may call score(), load() and learner_ssim().
  std::optional<memory::Clip> push(const robot::Image& image, int tick);
  MemoryScore score(const memory::Clip& window);
  /// Throws vemx::IncompatibleModel("model", ...) unless `checkpoint` could replace the current weights
  /// (same architecture and input size, every tensor's shape), or its threshold fits the score as the
  /// constructor requires, or vemx::InvalidArgument naming a hyperparameter of the wrong type. Safe from any
  /// thread beside the trial's.
  void check(const ModelCheckpoint& checkpoint) const;
  /// Replaces the weights (both twins); refused, changing nothing, as check() refuses.
  void load(const ModelCheckpoint& checkpoint);
  /// lstm-learning: the clips rehearsal mixes into the learning steps. Throws vemx::InvalidArgument when a
  /// clip does not fit the model, std::logic_error for a memory that does not learn.
  void set_rehearsal_clips(std::vector<memory::Clip> clips);
  /// lstm-learning: the learner's mean SSIM on `clips`. Throws std::logic_error for a memory that does not learn.
  double learner_ssim(const std::vector<memory::Clip>& clips);
  /// lstm-learning: the learner's weights now (a weights archive) and the learning steps taken so far.
  /// Throws std::logic_error for a memory that does not learn.
  std::vector<char> learner_weights();
  std::uint64_t learning_steps() const;

 private:
  std::string model_id_;
  bool learning_ = false;
  VisualMemoryConfig config_;
  std::unique_ptr<memory::EpisodicMemory> memory_;  ///< the model (with its learner twin when learning)
  memory::ClipBuffer clips_;
  int scored_ = 0;
};

}  // namespace vemx::explorer
