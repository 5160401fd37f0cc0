// The novelty scores of novelty_score.hpp: which frames the lagged score compares, the feed order, the
// settings' refusals by their exact messages, and the manifest's record of a score.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vemx/common/errors.hpp"
#include "vemx/memory/episodic_memory.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/memory/novelty_score.hpp"
#include "vemx/memory/ssim.hpp"

using namespace vemx;
using namespace vemx::memory;

namespace {

/// A window of `frames` 64 px frames, frame i a gradient scaled by (i + 1) / frames, so every frame differs.
Clip window_of(int frames) {
  Clip window;
  for (int i = 0; i < frames; ++i) {
    GreyImage f{64, 64, std::vector<float>(64 * 64)};
    for (int p = 0; p < 64 * 64; ++p) f.pixels[std::size_t(p)] = float((p % 64) / 63.0 * (i + 1) / frames);
    window.push_back(std::move(f));
  }
  return window;
}

NoveltyScoreConfig lagged(int window, int lag, int scored) {
  NoveltyScoreConfig c;
  c.kind = ScoreKind::lagged;
  c.window_frames = window;
  c.lag_frames = lag;
  c.scored_frame = scored;
  return c;
}

std::string refusal(const NoveltyScoreConfig& c, int frames_per_clip) {
  try {
    validate(c, frames_per_clip, "memory.score.");
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

TEST(NoveltyScore, TheLaggedScoreComparesOneReconstructionWithTheFrameLagFramesBeforeIt) {
  ConvLstmAutoencoder model(ConvLstmConfig{}, 3);
  const Clip window = window_of(15);
  const NoveltyScoreConfig code = lagged(15, 10, 4);  // the paper's code: frame 14 back against the reconstruction of frame 4 back
  const ClipScore score = score_window(model, window, code, {});
  const Clip clip(window.end() - 10, window.end());
  const Clip reconstruction = model.reconstruct(clip);
  ASSERT_EQ(score.frame_ssim.size(), 1u);
  ASSERT_EQ(score.reconstruction.size(), 1u);
  EXPECT_EQ(score.reconstruction[0].pixels, reconstruction[5].pixels) << "the 5th newest of the clip";
  EXPECT_EQ(&compared_frame(window, code), &window[0]) << "14 frames back from the newest of 15";
  EXPECT_DOUBLE_EQ(score.ssim, ssim(window[0], reconstruction[5]));
  EXPECT_DOUBLE_EQ(score.frame_ssim[0], score.ssim);

  // With no lag the pair is one frame and its own reconstruction: the text's score of that frame.
  const ClipScore no_lag = score_window(model, window, lagged(15, 0, 4), {});
  const ClipScore text = score_window(model, clip, NoveltyScoreConfig{}, {});
  EXPECT_DOUBLE_EQ(no_lag.ssim, text.frame_ssim[5]);
  EXPECT_EQ(&compared_frame(clip, NoveltyScoreConfig{}), &clip.back());
}

TEST(NoveltyScore, AlignmentUndoesASidewaysShiftOfTheWholeView) {
  ConvLstmAutoencoder model(ConvLstmConfig{}, 3);
  // A view turning: each frame the previous one moved 2 px to the left (a bright bar among stripes).
  Clip window;
  for (int i = 0; i < 15; ++i) {
    GreyImage f{64, 64, std::vector<float>(64 * 64)};
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) f.pixels[std::size_t(y * 64 + x)] = float(0.5 + 0.4 * std::sin((x + 2 * i) * 0.4 + y * 0.05));
    window.push_back(std::move(f));
  }
  NoveltyScoreConfig aligned = lagged(15, 3, 0), unaligned = aligned;
  aligned.align_px = 12;
  const ClipScore a = score_window(model, window, aligned, {}), u = score_window(model, window, unaligned, {});
  // The truth 3 frames back, shifted by the 6 px of the turn, against the newest frame's reconstruction.
  const Clip clip(window.end() - 10, window.end());
  const GreyImage recon = model.reconstruct(clip).back();
  auto crop = [](const GreyImage& g, int x0) {
    GreyImage out{58, 64, std::vector<float>(58 * 64)};
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 58; ++x) out.pixels[std::size_t(y * 58 + x)] = g.pixels[std::size_t(y * 64 + x0 + x)];
    return out;
  };
  EXPECT_DOUBLE_EQ(a.ssim, ssim(crop(window[11], 6), crop(recon, 0))) << "truth(x + 6) against the reconstruction(x)";
  EXPECT_DOUBLE_EQ(u.ssim, ssim(window[11], recon));
  ASSERT_EQ(a.frame_columns[0].size(), u.frame_columns[0].size()) << "the full frame's columns either way";
  EXPECT_DOUBLE_EQ(a.frame_columns[0].back(), a.ssim) << "a column the pair does not share takes its mean";
}

TEST(NoveltyScore, NewestFirstFeedsTheClipReversedAndReportsItOldestFirst) {
  ConvLstmAutoencoder model(ConvLstmConfig{}, 3);
  const Clip clip = window_of(10);
  NoveltyScoreConfig newest_first;
  newest_first.feed_order = FeedOrder::newest_first;
  const ClipScore score = score_window(model, clip, newest_first, {});
  const Clip reversed(clip.rbegin(), clip.rend());
  const Clip reconstruction = model.reconstruct(reversed);
  ASSERT_EQ(score.reconstruction.size(), 10u);
  EXPECT_EQ(score.reconstruction[9].pixels, reconstruction[0].pixels) << "the newest frame, fed first, is reported last";
  EXPECT_DOUBLE_EQ(score.frame_ssim[9], ssim(clip[9], reconstruction[0]));
  EXPECT_EQ(model_clip(window_of(12), 10, FeedOrder::newest_first)[0].pixels, window_of(12)[11].pixels);
}

TEST(NoveltyScore, SettingsOutOfRangeAreRefusedByName) {
  EXPECT_EQ(refusal(lagged(15, 10, 4), 10), "accepted") << "the paper code's values";
  EXPECT_EQ(refusal(lagged(15, 10, 10), 10), "memory.score.scored_frame: must be below the model's clip of 10 frames (0: the newest), is 10");
  EXPECT_EQ(refusal(lagged(15, 3, 1), 1), "memory.score.scored_frame: must be below the model's clip of 1 frames (0: the newest), is 1");
  EXPECT_EQ(refusal(lagged(9, 3, 0), 10), "memory.score.window_frames: must hold the model's clip of 10 frames, is 9");
  EXPECT_EQ(refusal(lagged(15, 11, 4), 10),
            "memory.score.lag_frames: scored_frame + lag_frames must be below window_frames (4 + 11 frames back do not fit a window of 15)");
  EXPECT_EQ(refusal(lagged(15, 10, 5), 10),
            "memory.score.lag_frames: scored_frame + lag_frames must be below window_frames (5 + 10 frames back do not fit a window of 15)");
  EXPECT_EQ(refusal(lagged(15, 64, 0), 10), "memory.score.lag_frames: must be in [0, 63] frames");
  EXPECT_EQ(refusal(lagged(65, 3, 0), 10), "memory.score.window_frames: must be in [1, 64] frames");
  EXPECT_EQ(refusal(lagged(5, 64, 9), 10), "memory.score.lag_frames: must be in [0, 63] frames") << "ranges first";
  NoveltyScoreConfig text = lagged(5, 20, 20);
  text.kind = ScoreKind::reconstruction;
  EXPECT_EQ(refusal(text, 10), "accepted") << "the reconstruction score ignores the lagged settings";
}

TEST(NoveltyScore, AnEpisodicMemoryTakesWindowsOfItsScore) {
  EpisodicMemoryConfig config;
  config.score = lagged(15, 10, 4);
  EpisodicMemory memory(std::make_unique<ConvLstmAutoencoder>(ConvLstmConfig{}, 3), config);
  EXPECT_EQ(memory.window_frames(), 15);
  ConvLstmAutoencoder twin(ConvLstmConfig{}, 3);
  EXPECT_DOUBLE_EQ(memory.score(window_of(15)).ssim, score_window(twin, window_of(15), config.score, {}).ssim);
  try {
    memory.score(window_of(10));
    ADD_FAILURE() << "a clip of the model's length is not a window of the lagged score";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "window: 10 frames, the score takes 15");
  }
  config.score.scored_frame = 12;
  try {
    EpisodicMemory refused(std::make_unique<ConvLstmAutoencoder>(ConvLstmConfig{}, 3), config);
    ADD_FAILURE() << "accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "score.scored_frame: must be below the model's clip of 10 frames (0: the newest), is 12");
  }
}

TEST(NoveltyScore, AManifestRecordsTheScoreAThresholdWasDerivedUnder) {
  EXPECT_EQ(to_json(NoveltyScoreConfig{}).dump(), R"({"feed_order":"oldest_first","kind":"reconstruction"})");
  EXPECT_EQ(to_json(lagged(15, 10, 4)).dump(),
            R"({"align_px":0,"feed_order":"oldest_first","kind":"lagged","lag_frames":10,"scored_frame":4,"window_frames":15})");
  EXPECT_EQ(score_from_json(to_json(lagged(15, 3, 0))), lagged(15, 3, 0));
  EXPECT_EQ(describe(lagged(15, 10, 4)), "lagged (window 15, lag 10, scored frame 4, oldest_first)");
  try {
    score_from_json(nlohmann::json{{"kind", "lagged"}, {"window_frames", 15}, {"scored_frame", 4}});
    ADD_FAILURE() << "accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "score.lag_frames: missing or not an integer");
  }
  try {
    score_from_json(nlohmann::json{{"kind", "motion"}});
    ADD_FAILURE() << "accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "score.kind: 'motion' is neither reconstruction nor lagged");
  }
}
