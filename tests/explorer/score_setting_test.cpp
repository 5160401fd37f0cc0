// The memory's score as a trial setting: memory.score.* set by name, refused by name, and a checkpoint's
// threshold used only under the score it was derived under.
#include <gtest/gtest.h>

#include <string>

#include "../support/refusal.hpp"
#include "../support/shipped_checkpoint.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/explorer/settings.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/visual_memory.hpp"
#include "vemx/model_store/store.hpp"

using namespace vemx;

namespace {

explorer::ModelCheckpoint shipped(const std::string& file_name) { return test::shipped_checkpoint(file_name); }

/// The refusal of a memory of `checkpoint` with `config`, or "accepted".
std::string refusal(const explorer::ModelCheckpoint& checkpoint, const explorer::VisualMemoryConfig& config) {
  return test::refusal([&] { explorer::VisualMemory memory(checkpoint, false, config); });
}

/// The score a shipped checkpoint's threshold was not derived under: the other kind.
explorer::VisualMemoryConfig other_score(const explorer::ModelCheckpoint& checkpoint) {
  explorer::VisualMemoryConfig config;
  const memory::NoveltyScoreConfig derived = memory::score_from_json(checkpoint.novelty_threshold_score);
  config.score = derived;
  config.score.kind = derived.kind == memory::ScoreKind::lagged ? memory::ScoreKind::reconstruction : memory::ScoreKind::lagged;
  config.score.scored_frame = 0;  // fits a model of one frame as well
  return config;
}

}  // namespace

TEST(ScoreSetting, EveryScoreSettingIsATrialSettingRecordedByName) {
  explorer::TrialConfig config;
  explorer::apply_setting(config, "memory.score.kind", "lagged");
  explorer::apply_setting(config, "memory.score.lag_frames", "3");
  explorer::apply_setting(config, "memory.score.align_px", "12");
  EXPECT_EQ(config.memory.score.kind, memory::ScoreKind::lagged);
  EXPECT_EQ(config.memory.score.lag_frames, 3);
  EXPECT_EQ(explorer::setting_value(config, "memory.score.kind"), "lagged");
  EXPECT_EQ(explorer::setting_value(config, "memory.score.window_frames"), "15");
  EXPECT_EQ(explorer::setting_value(config, "memory.score.scored_frame"), std::to_string(config.memory.score.scored_frame));
  EXPECT_EQ(explorer::setting_value(config, "memory.score.feed_order"), "oldest_first");
  EXPECT_EQ(explorer::setting_value(config, "memory.score.align_px"), "12");
  try {
    explorer::apply_setting(config, "memory.score.kind", "motion");
    ADD_FAILURE() << "accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "memory.score.kind");
  }
}

TEST(ScoreSetting, RulesOfTheModelsClipAreRefusedByTheSettingsName) {
  explorer::VisualMemoryConfig config;
  config.checkpoint_threshold = false;
  config.score.kind = memory::ScoreKind::lagged;
  config.score.window_frames = 15;
  config.score.lag_frames = 3;
  config.score.scored_frame = 4;
  EXPECT_EQ(refusal(shipped("baseline-convlstm.pt"), config), "accepted");
  EXPECT_EQ(refusal(shipped("baseline-vae.pt"), config),
            "memory.score.scored_frame: must be below the model's clip of 1 frames (0: the newest), is 4");
  config.score.scored_frame = 0;
  config.score.window_frames = 3;
  EXPECT_EQ(refusal(shipped("baseline-convlstm.pt"), config), "memory.score.window_frames: must hold the model's clip of 10 frames, is 3");
  config.score.align_px = 33;
  EXPECT_EQ(refusal(shipped("baseline-convlstm.pt"), config), "memory.score.align_px: must be in [0, 32] px");
}

TEST(ScoreSetting, ACheckpointsThresholdIsUsedOnlyUnderTheScoreItWasDerivedUnder) {
  for (const char* file : {"baseline-convlstm.pt", "baseline-vae.pt"}) {
    SCOPED_TRACE(file);
    const explorer::ModelCheckpoint checkpoint = shipped(file);
    ASSERT_TRUE(checkpoint.novelty_threshold.has_value());
    explorer::VisualMemoryConfig same;
    same.score = memory::score_from_json(checkpoint.novelty_threshold_score);
    EXPECT_EQ(refusal(checkpoint, same), "accepted");

    explorer::VisualMemoryConfig other = other_score(checkpoint);
    EXPECT_EQ(refusal(checkpoint, other), "memory.score: the checkpoint's novelty_threshold was derived under the score " +
                                              memory::describe(same.score) + ", this trial scores " + memory::describe(other.score) +
                                              ": derive one for this score (vemx-memory threshold --write), or set curiosity.ssim_threshold");
    other.checkpoint_threshold = false;  // what setting curiosity.ssim_threshold does
    EXPECT_EQ(refusal(checkpoint, other), "accepted");
  }
}

TEST(ScoreSetting, AThresholdFromBeforeScoresIsTheReconstructionScores) {
  explorer::ModelCheckpoint checkpoint = shipped("baseline-convlstm.pt");
  checkpoint.novelty_threshold_score = nullptr;
  explorer::VisualMemoryConfig reconstruction;
  reconstruction.score = memory::NoveltyScoreConfig{};
  reconstruction.score.kind = memory::ScoreKind::reconstruction;
  EXPECT_EQ(refusal(checkpoint, reconstruction), "accepted");
  explorer::VisualMemoryConfig lagged = reconstruction;
  lagged.score.kind = memory::ScoreKind::lagged;
  EXPECT_EQ(refusal(checkpoint, lagged),
            "memory.score: the checkpoint's novelty_threshold was derived under the score reconstruction (oldest_first), "
            "this trial scores " +
                memory::describe(lagged.score) + ": derive one for this score (vemx-memory threshold --write), or set curiosity.ssim_threshold");
}
