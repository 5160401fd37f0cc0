#pragma once
// How a clip's reconstruction becomes the novelty signal, for any architecture. Two scores:
//  - reconstruction (the paper's text): the mean over the clip's frames of SSIM(frame, its reconstruction).
//    A scene that moves the way it looks costs nothing: the memory sees appearance only.
//  - lagged (the paper's published code, lstmAE.py's inference callback): the memory keeps a window of the
//    last `window_frames` frames, feeds the model the newest frames_per_clip() of them, and scores one pair:
//    the reconstruction of the frame `scored_frame` frames back from the newest against the ground-truth
//    frame `lag_frames` before that one. Whatever moves in between lowers the score. The code's values:
//    a window of 15, the 5th newest frame (4 back), 10 frames before it, fed newest first; at its camera's
//    30 Hz the pair is 0.33 s apart.
// With lag_frames 0 the lagged score is the text's score of one frame. A window is oldest frame first.

#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "vemx/fields/fields.hpp"
#include "vemx/memory/novelty_model.hpp"

namespace vemx::memory {

enum class ScoreKind { reconstruction, lagged };
inline constexpr fields::Choice<ScoreKind> kScoreKinds[] = {{ScoreKind::reconstruction, "reconstruction"}, {ScoreKind::lagged, "lagged"}};
/// The order the model is fed a clip in. vemx's checkpoints are trained oldest first; the paper's code fed
/// (and trained) its model newest first.
enum class FeedOrder { oldest_first, newest_first };
inline constexpr fields::Choice<FeedOrder> kFeedOrders[] = {{FeedOrder::oldest_first, "oldest_first"}, {FeedOrder::newest_first, "newest_first"}};

struct NoveltyScoreConfig {
  ScoreKind kind = ScoreKind::reconstruction;
  int window_frames = 15;  ///< lagged: frames kept (the code's FIFO of 15)
  int lag_frames = 10;     ///< lagged: frames between the ground-truth frame and the reconstructed one (the code's 10)
  int scored_frame = 4;    ///< lagged: frames back from the newest whose reconstruction is scored (the code's 5th newest: 4)
  FeedOrder feed_order = FeedOrder::oldest_first;
  /// lagged: before comparing, the ground-truth frame is shifted sideways by the whole pixels (up to this
  /// many) that best align it with the newer ground-truth frame whose reconstruction it is compared with,
  /// and the two are compared where they overlap: the
  /// robot's own turn between the two frames moves the whole view sideways, which the paper's slowly turning
  /// robot at 30 Hz barely saw, and which would otherwise swamp what moves in the scene. 0: not aligned (the
  /// paper's code).
  int align_px = 0;

  static constexpr auto fields() {
    using S = NoveltyScoreConfig;
    using namespace vemx::fields;
    return std::tuple{
        choice("kind", &S::kind, kScoreKinds,
               "reconstruction: each frame against its own reconstruction (the paper's text); lagged: one reconstruction against the frame "
               "lag_frames before it (the paper's code)"),
        number("window_frames", &S::window_frames, "frames", closed(1, 64), "lagged: frames the memory keeps"),
        number("lag_frames", &S::lag_frames, "frames", closed(0, 63), "lagged: frames from the ground-truth frame to the reconstructed one"),
        number("scored_frame", &S::scored_frame, "frames", closed(0, 63), "lagged: frames back from the newest whose reconstruction is scored"),
        choice("feed_order", &S::feed_order, kFeedOrders, "the order the model is fed the clip in (vemx's checkpoints: oldest_first)"),
        number("align_px", &S::align_px, "px", closed(0, 32),
               "lagged: the sideways shift, up to this many pixels, that best aligns the pair before it is compared (the robot's own turn); 0: none "
               "(the "
               "paper's code)"),
    };
  }
  bool operator==(const NoveltyScoreConfig&) const = default;
};

/// Checks the ranges and the rules between them for a model of `frames_per_clip` frames; throws
/// vemx::InvalidArgument naming the field under `prefix` ("memory.score.scored_frame: ...").
void validate(const NoveltyScoreConfig& config, int frames_per_clip, const std::string& prefix = "");

/// Frames a window holds: frames_per_clip for the reconstruction score, window_frames for the lagged one.
int window_frames(const NoveltyScoreConfig& config, int frames_per_clip);

/// The model's clip from a window (oldest first): its newest frames_per_clip frames, in the feed order.
Clip model_clip(const Clip& window, int frames_per_clip, FeedOrder order);

/// The window's score by `model`. For the lagged score, frame_ssim and frame_columns hold the one pair and
/// reconstruction the one reconstructed frame. Throws vemx::InvalidArgument when the window does not fit.
ClipScore score_window(NoveltyModel& model, const Clip& window, const NoveltyScoreConfig& config, const SsimConfig& ssim);
/// The ground-truth frame of the window that score_window() compares with the last reconstruction it returns:
/// the newest frame for the reconstruction score, the frame scored_frame + lag_frames back for the lagged one.
const GreyImage& compared_frame(const Clip& window, const NoveltyScoreConfig& config);

/// The score as a manifest records what a threshold was derived under: {"kind": "reconstruction"}, or for
/// the lagged score also its window, lag, scored frame and feed order.
nlohmann::json to_json(const NoveltyScoreConfig& config);
/// Reads to_json()'s object; throws vemx::InvalidArgument naming the key.
NoveltyScoreConfig score_from_json(const nlohmann::json& j);
/// "reconstruction", or "lagged (window 15, lag 10, scored frame 4, oldest_first)".
std::string describe(const NoveltyScoreConfig& config);

}  // namespace vemx::memory
