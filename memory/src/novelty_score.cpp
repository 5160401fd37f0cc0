#include "vemx/memory/novelty_score.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vemx/common/errors.hpp"

namespace vemx::memory {

namespace {

/// Columns [x0, x0 + width) of an image.
GreyImage columns(const GreyImage& image, int x0, int width) {
  GreyImage out{width, image.height, std::vector<float>(std::size_t(width) * std::size_t(image.height))};
  for (int y = 0; y < image.height; ++y)
    std::copy_n(image.pixels.begin() + std::ptrdiff_t(y * image.width + x0), width, out.pixels.begin() + std::ptrdiff_t(y * width));
  return out;
}

/// The sideways shift dx in [-max_px, max_px] for which truth(x) best matches other(x + dx) (least mean
/// squared difference over their overlap); ties go to the smaller shift.
int best_shift(const GreyImage& truth, const GreyImage& other, int max_px) {
  int best = 0;
  double best_error = std::numeric_limits<double>::infinity();
  for (int magnitude = 0; magnitude <= max_px; ++magnitude) {
    for (int dx : {magnitude, -magnitude}) {
      const int x_from = std::max(0, -dx), x_to = std::min(truth.width, truth.width - dx);
      double error = 0.0;
      for (int y = 0; y < truth.height; ++y) {
        const float* a = truth.pixels.data() + std::ptrdiff_t(y * truth.width);
        const float* b = other.pixels.data() + std::ptrdiff_t(y * other.width + dx);
        for (int x = x_from; x < x_to; ++x) error += double(a[x] - b[x]) * double(a[x] - b[x]);
      }
      error /= double(x_to - x_from) * truth.height;
      if (error < best_error) best_error = error, best = dx;
      if (magnitude == 0) break;
    }
  }
  return best;
}

}  // namespace

void validate(const NoveltyScoreConfig& c, int frames_per_clip, const std::string& prefix) {
  fields::check(c, prefix);
  if (c.kind != ScoreKind::lagged) return;
  const std::string clip = std::to_string(frames_per_clip);
  require(c.scored_frame < frames_per_clip, prefix + "scored_frame",
          "must be below the model's clip of " + clip + " frames (0: the newest), is " + std::to_string(c.scored_frame));
  require(c.window_frames >= frames_per_clip, prefix + "window_frames",
          "must hold the model's clip of " + clip + " frames, is " + std::to_string(c.window_frames));
  require(c.scored_frame + c.lag_frames < c.window_frames, prefix + "lag_frames",
          "scored_frame + lag_frames must be below window_frames (" + std::to_string(c.scored_frame) + " + " + std::to_string(c.lag_frames) +
              " frames back do not fit a window of " + std::to_string(c.window_frames) + ")");
}

int window_frames(const NoveltyScoreConfig& c, int frames_per_clip) { return c.kind == ScoreKind::lagged ? c.window_frames : frames_per_clip; }

Clip model_clip(const Clip& window, int frames_per_clip, FeedOrder order) {
  require(int(window.size()) >= frames_per_clip, "window",
          std::to_string(window.size()) + " frames, the model takes " + std::to_string(frames_per_clip));
  Clip clip(window.end() - frames_per_clip, window.end());
  if (order == FeedOrder::newest_first) std::reverse(clip.begin(), clip.end());
  return clip;
}

ClipScore score_window(NoveltyModel& model, const Clip& window, const NoveltyScoreConfig& c, const SsimConfig& ssim) {
  const int frames = model.frames_per_clip();
  require(int(window.size()) == window_frames(c, frames), "window",
          std::to_string(window.size()) + " frames, the score takes " + std::to_string(window_frames(c, frames)));
  if (c.kind == ScoreKind::reconstruction && c.feed_order == FeedOrder::oldest_first) return model.score(window, ssim);
  const Clip clip = model_clip(window, frames, c.feed_order);
  ClipScore fed = model.score(clip, ssim);
  if (c.feed_order == FeedOrder::newest_first) {  // back to oldest first, as ClipScore promises
    std::reverse(fed.frame_ssim.begin(), fed.frame_ssim.end());
    std::reverse(fed.frame_columns.begin(), fed.frame_columns.end());
    std::reverse(fed.reconstruction.begin(), fed.reconstruction.end());
  }
  if (c.kind == ScoreKind::reconstruction) return fed;
  // The pair: the reconstruction `scored_frame` back from the newest, the frame `lag_frames` before it.
  GreyImage reconstructed = std::move(fed.reconstruction[std::size_t(frames - 1 - c.scored_frame)]);
  const GreyImage& truth = compared_frame(window, c);
  SsimProfile profile;
  const int max_shift = std::min(c.align_px, truth.width / 2);
  // The shift is the one between the two ground-truth frames, the camera's own turn, and not the one that
  // best fits the reconstruction to the truth (a poor reconstruction of a busy scene fits some shift better).
  const GreyImage& newer = window[window.size() - 1 - std::size_t(c.scored_frame)];
  if (const int dx = max_shift > 0 ? best_shift(truth, newer, max_shift) : 0; dx != 0) {
    const int overlap = truth.width - std::abs(dx), x0 = std::max(0, dx);
    profile = ssim_profile(columns(truth, std::max(0, -dx), overlap), columns(reconstructed, x0, overlap), ssim);
    // The column profile in the reconstructed frame's columns, as an unaligned pair gives it (what the view's
    // directions are read from); the columns the two frames do not share take the pair's mean.
    const int radius = (overlap - int(profile.columns.size())) / 2;
    std::vector<double> full(std::size_t(truth.width - 2 * radius), profile.ssim);
    std::copy(profile.columns.begin(), profile.columns.end(), full.begin() + x0);
    profile.columns = std::move(full);
  } else {
    profile = ssim_profile(truth, reconstructed, ssim);
  }
  ClipScore out;
  out.ssim = profile.ssim;
  out.frame_ssim = {profile.ssim};
  out.frame_columns = {std::move(profile.columns)};
  out.reconstruction = {std::move(reconstructed)};
  return out;
}

const GreyImage& compared_frame(const Clip& window, const NoveltyScoreConfig& c) {
  require(!window.empty(), "window", "no frames");
  if (c.kind == ScoreKind::reconstruction) return window.back();
  const std::size_t back = std::size_t(c.scored_frame + c.lag_frames);
  require(back < window.size(), "window", std::to_string(window.size()) + " frames, the score looks " + std::to_string(back) + " back");
  return window[window.size() - 1 - back];
}

nlohmann::json to_json(const NoveltyScoreConfig& c) {
  nlohmann::json j{{"kind", fields::name_of(kScoreKinds, c.kind)}};
  if (c.kind == ScoreKind::lagged) {
    j["window_frames"] = c.window_frames;
    j["lag_frames"] = c.lag_frames;
    j["scored_frame"] = c.scored_frame;
    j["align_px"] = c.align_px;
  }
  j["feed_order"] = fields::name_of(kFeedOrders, c.feed_order);
  return j;
}

NoveltyScoreConfig score_from_json(const nlohmann::json& j) {
  require(j.is_object(), "score", "must be an object");
  NoveltyScoreConfig c;
  auto text = [&](const char* key) -> std::string {
    require(j.contains(key) && j.at(key).is_string(), std::string("score.") + key, "missing or not a string");
    return j.at(key).get<std::string>();
  };
  auto integer = [&](const char* key) -> int {
    require(j.contains(key) && j.at(key).is_number_integer(), std::string("score.") + key, "missing or not an integer");
    return j.at(key).get<int>();
  };
  const std::optional<ScoreKind> kind = fields::value_of(kScoreKinds, text("kind"));
  require(kind.has_value(), "score.kind", "'" + text("kind") + "' is neither reconstruction nor lagged");
  c.kind = *kind;
  if (j.contains("feed_order")) {
    const std::optional<FeedOrder> order = fields::value_of(kFeedOrders, text("feed_order"));
    require(order.has_value(), "score.feed_order", "'" + text("feed_order") + "' is neither oldest_first nor newest_first");
    c.feed_order = *order;
  }
  if (c.kind == ScoreKind::lagged) {
    c.window_frames = integer("window_frames");
    c.lag_frames = integer("lag_frames");
    c.scored_frame = integer("scored_frame");
    if (j.contains("align_px")) c.align_px = integer("align_px");
  }
  return c;
}

std::string describe(const NoveltyScoreConfig& c) {
  const std::string order = fields::name_of(kFeedOrders, c.feed_order);
  if (c.kind == ScoreKind::reconstruction) return "reconstruction (" + order + ")";
  return "lagged (window " + std::to_string(c.window_frames) + ", lag " + std::to_string(c.lag_frames) + ", scored frame " +
         std::to_string(c.scored_frame) + (c.align_px > 0 ? ", aligned up to " + std::to_string(c.align_px) + " px" : "") + ", " + order + ")";
}

}  // namespace vemx::memory
