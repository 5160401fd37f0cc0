#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "vemx/memory/clip_buffer.hpp"
#include "vemx/memory/episodic_memory.hpp"
#include "vemx/memory/models.hpp"

using namespace vemx::memory;

namespace {

GreyImage constant(int size, float value) { return {size, size, std::vector<float>(std::size_t(size * size), value)}; }

/// A bright square moving across a dark frame: a little clip with motion to learn.
Clip moving_square(int size, int frames, int start) {
  Clip clip;
  for (int t = 0; t < frames; ++t) {
    GreyImage f = constant(size, 0.2f);
    for (int y = size / 4; y < size / 2; ++y)
      for (int x = start + 2 * t; x < start + 2 * t + size / 4; ++x) f.pixels[std::size_t(y * size + (x % size))] = 0.9f;
    clip.push_back(f);
  }
  return clip;
}

double max_difference(const Clip& a, const Clip& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < a[i].pixels.size(); ++j) worst = std::max(worst, double(std::abs(a[i].pixels[j] - b[i].pixels[j])));
  return worst;
}

}  // namespace

TEST(ClipBuffer, KeepsTheLastFramesOldestFirst) {
  ClipBuffer buffer(3);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(buffer.full(), i >= 3);
    buffer.push(constant(8, float(i)));
  }
  const Clip clip = buffer.clip();
  ASSERT_EQ(clip.size(), 3u);
  EXPECT_EQ(clip[0].pixels[0], 2.0f) << "oldest first (the paper's code reversed them)";
  EXPECT_EQ(clip[2].pixels[0], 4.0f);
}

TEST(ClipBuffer, StrideKeepsEveryNthFrame) {
  ClipBuffer buffer(3, 2);
  for (int i = 0; i < 7; ++i) buffer.push(constant(8, float(i)));
  const Clip clip = buffer.clip();
  EXPECT_EQ(clip[0].pixels[0], 2.0f);
  EXPECT_EQ(clip[1].pixels[0], 4.0f);
  EXPECT_EQ(clip[2].pixels[0], 6.0f);
}

TEST(ClipBuffer, RefusesMixedSizesAndEarlyClips) {
  ClipBuffer buffer(10);
  buffer.push(constant(8, 0));
  EXPECT_THROW(buffer.push(constant(16, 0)), std::invalid_argument);
  EXPECT_THROW(buffer.clip(), std::logic_error);
  EXPECT_THROW(ClipBuffer(0), std::invalid_argument);
}

TEST(Ssim, IdenticalImagesScoreOneAndSizesMustMatch) {
  GreyImage a = constant(32, 0.3f);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) a.pixels[i] = float(i % 7) / 7.0f;
  EXPECT_NEAR(ssim(a, a), 1.0, 1e-12);
  EXPECT_NEAR(ssim(a, a, {.mode = SsimMode::skimage}), 1.0, 1e-12);
  GreyImage b = a;
  for (float& p : b.pixels) p = 1.0f - p;
  EXPECT_LT(ssim(a, b), 0.0) << "an inverted image is anti-correlated";
  EXPECT_THROW(ssim(a, constant(16, 0)), std::invalid_argument);
  EXPECT_THROW(ssim(constant(8, 0), constant(8, 0)), std::invalid_argument) << "8 px is under the 11 px window";
  EXPECT_EQ(ssim_mode_from_string("skimage"), SsimMode::skimage);
  EXPECT_THROW(ssim_mode_from_string("ms-ssim"), std::invalid_argument);
}

TEST(Ssim, TheProfileIsTheMapsMeanDownEachColumnAndFollowsWhereTheImagesDiffer) {
  GreyImage a = constant(32, 0.3f);
  for (std::size_t i = 0; i < a.pixels.size(); ++i) a.pixels[i] = float((i * 7) % 11) / 11.0f;
  GreyImage b = a;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 16; ++x) b.pixels[std::size_t(y * 32 + x)] = 1.0f - b.pixels[std::size_t(y * 32 + x)];  // the left half inverted
  for (const SsimConfig& config : {SsimConfig{}, SsimConfig{.mode = SsimMode::skimage}}) {
    const SsimProfile profile = ssim_profile(a, b, config);
    const int radius = config.mode == SsimMode::skimage ? 3 : 5;
    ASSERT_EQ(profile.columns.size(), std::size_t(32 - 2 * radius));
    EXPECT_EQ(profile.ssim, ssim(a, b, config)) << "the same number as ssim()";
    double mean = 0;
    for (double c : profile.columns) mean += c / double(profile.columns.size());
    EXPECT_NEAR(mean, profile.ssim, 1e-12);
    // Column j is the window centred on pixel column j + radius, over pixel columns j to j + 2 radius.
    for (std::size_t j = 0; j < profile.columns.size(); ++j) {
      if (int(j) >= 16) {
        EXPECT_DOUBLE_EQ(profile.columns[j], 1.0) << "column " << j << " sees only equal pixels";
      } else if (int(j) + 2 * radius < 16) {
        EXPECT_LT(profile.columns[j], 0.0) << "column " << j << " sees only inverted pixels";
      }
    }
  }
}

TEST(ConvLstm, ReconstructsAllFramesInShape) {
  ConvLstmAutoencoder model;
  const Clip out = model.reconstruct(moving_square(64, 10, 0));
  ASSERT_EQ(out.size(), 10u);
  for (const GreyImage& f : out) {
    EXPECT_EQ(f.width, 64);
    EXPECT_EQ(f.height, 64);
    for (float p : f.pixels) ASSERT_TRUE(p > 0.0f && p < 1.0f) << "sigmoid output";
  }
  EXPECT_THROW(model.reconstruct(moving_square(64, 9, 0)), std::invalid_argument) << "9 frames";
  EXPECT_THROW(model.reconstruct(moving_square(32, 10, 0)), std::invalid_argument) << "32 px";
  ConvLstmConfig big;
  big.size = 128;
  EXPECT_EQ(ConvLstmAutoencoder(big).reconstruct(moving_square(128, 10, 0)).front().width, 128);
}

TEST(ConvLstm, TrainingStepsLowerTheLoss) {
  ConvLstmConfig config;
  config.learning_rate = 1e-3;  // faster than the paper's 1e-4, to show learning in a few steps
  ConvLstmAutoencoder model(config, 1);
  const Clip a = moving_square(64, 10, 0), b = moving_square(64, 10, 20);
  const double first = model.train_step(a);
  double last = 0;
  for (int i = 0; i < 15; ++i) last = model.train_step(i % 2 ? a : b);
  last = model.train_step(a);
  EXPECT_LT(last, 0.5 * first) << first << " -> " << last;
}

/// The configurations the default path is checked in against the reference path: the shipped one, without
/// LayerNorm, and a small one whose channel counts are no multiple of a vector's width, at another size.
std::vector<ConvLstmConfig> equivalence_configs() {
  ConvLstmConfig shipped, plain, odd;
  plain.layer_norm = false;
  odd.size = 32, odd.encoder_channels = 20, odd.lstm_channels = 13, odd.bottleneck_channels = 7;
  std::vector<ConvLstmConfig> configs{shipped, plain, odd};
  for (ConvLstmConfig& c : configs) c.learning_rate = 1e-3;
  return configs;
}

TEST(ConvLstm, TheDefaultPathIsTheReferencePathsFunction) {
  for (const ConvLstmConfig& config : equivalence_configs()) {
    SCOPED_TRACE("size " + std::to_string(config.size) + ", layer_norm " + std::to_string(config.layer_norm));
    const int s = config.size;
    ConvLstmAutoencoder fast(config, 7), reference(config, 7);
    reference.set_reference_path(true);
    // Trained a little, so the weights are not the initial ones; each trains its own way.
    for (int i = 0; i < 3; ++i) {
      const Clip c = moving_square(s, 10, 6 * i);
      const double expected = reference.train_step(c);
      EXPECT_NEAR(fast.train_step(c), expected, 1e-5 * expected) << "the same loss, step " << i;
    }
    const Clip clip = moving_square(s, 10, 30 % s);
    const Clip a = fast.reconstruct(clip), b = reference.reconstruct(clip);
    EXPECT_LT(max_difference(a, b), 1e-4);
    EXPECT_GT(max_difference(a, clip), 0.01) << "a real reconstruction, not the input";
    reference.set_reference_path(false);
    EXPECT_LT(max_difference(reference.reconstruct(clip), a), 1e-4) << "the two ways trained the same weights";
    EXPECT_NEAR(score_reconstruction(clip, a, {}).ssim, score_reconstruction(clip, b, {}).ssim, 1e-4);
  }
}

TEST(ConvLstm, TheDefaultPathsGradientsAreTheReferencePaths) {
  for (const ConvLstmConfig& config : equivalence_configs()) {
    SCOPED_TRACE("size " + std::to_string(config.size) + ", layer_norm " + std::to_string(config.layer_norm));
    ConvLstmAutoencoder model(config, 5);
    for (int i = 0; i < 2; ++i) model.train_step(moving_square(config.size, 10, 4 * i));
    const Clip clip = moving_square(config.size, 10, 3);
    const auto fast = model.loss_gradients(clip);
    model.set_reference_path(true);
    const auto reference = model.loss_gradients(clip);
    const std::vector<TensorShape> tensors = model.tensors();
    ASSERT_EQ(fast.size(), reference.size());
    for (std::size_t t = 0; t < fast.size(); ++t) {
      // Each tensor's gradient to within 1e-4 of its largest element: the two paths only sum in other orders.
      double scale = 0, worst = 0;
      for (std::size_t j = 0; j < fast[t].size(); ++j) {
        scale = std::max(scale, double(std::abs(reference[t][j])));
        worst = std::max(worst, double(std::abs(fast[t][j] - reference[t][j])));
      }
      EXPECT_GT(scale, 0.0) << tensors[t].name;
      EXPECT_LE(worst, 1e-4 * scale) << tensors[t].name << ": " << worst << " of " << scale;
    }
  }
}

TEST(ConvLstm, CheckpointRoundTripIsBitIdentical) {
  ConvLstmAutoencoder trained(ConvLstmConfig{}, 3);
  trained.train_step(moving_square(64, 10, 4));
  const std::vector<char> archive = trained.save_weights();
  ConvLstmAutoencoder loaded(ConvLstmConfig{}, 99);
  const Clip clip = moving_square(64, 10, 8);
  EXPECT_GT(max_difference(trained.reconstruct(clip), loaded.reconstruct(clip)), 0.0) << "different seeds differ";
  loaded.load_weights(archive);
  EXPECT_EQ(max_difference(trained.reconstruct(clip), loaded.reconstruct(clip)), 0.0);
}

TEST(ConvLstm, MismatchedOrCorruptCheckpointsAreRefusedAndTheModelStillAnswers) {
  ConvLstmAutoencoder model(ConvLstmConfig{}, 5);
  const Clip clip = moving_square(64, 10, 0);
  const Clip before = model.reconstruct(clip);
  ConvLstmConfig other;
  other.lstm_channels = 32;
  try {
    model.load_weights(ConvLstmAutoencoder(other).save_weights());
    FAIL() << "accepted another architecture";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has shape"), std::string::npos) << e.what();
  }
  std::vector<char> truncated = model.save_weights();
  truncated.resize(truncated.size() / 2);
  EXPECT_THROW(model.load_weights(truncated), std::invalid_argument);
  EXPECT_THROW(model.load_weights(VaeBaseline().save_weights()), std::invalid_argument);
  EXPECT_EQ(max_difference(before, model.reconstruct(clip)), 0.0) << "nothing changed";
}

TEST(ConvLstm, TheInferenceTwinSeesNewWeightsOnlyAfterACopy) {
  ConvLstmAutoencoder learner(ConvLstmConfig{}, 1), inference(ConvLstmConfig{}, 2);
  inference.copy_weights_from(learner);
  const Clip clip = moving_square(64, 10, 0);
  const Clip at_copy = inference.reconstruct(clip);
  EXPECT_EQ(max_difference(at_copy, learner.reconstruct(clip)), 0.0);
  learner.train_step(clip);
  EXPECT_EQ(max_difference(at_copy, inference.reconstruct(clip)), 0.0) << "the learner's step did not reach the twin";
  EXPECT_GT(max_difference(at_copy, learner.reconstruct(clip)), 0.0);
  inference.copy_weights_from(learner);
  EXPECT_EQ(max_difference(inference.reconstruct(clip), learner.reconstruct(clip)), 0.0);
}

TEST(ConvLstm, OverlappingClipsReconstructAsFromScratchWhateverChangedTheWeights) {
  ConvLstmAutoencoder model(ConvLstmConfig{}, 3), other(ConvLstmConfig{}, 4);
  other.train_step(moving_square(64, 10, 8));
  auto from_scratch = [&](const Clip& c) {
    ConvLstmAutoencoder fresh(ConvLstmConfig{}, 9);
    fresh.copy_weights_from(model);
    return fresh.reconstruct(c);
  };
  // A trial's clips: each two frames newer than the last, so eight of its frames were encoded already.
  for (int i = 0; i < 4; ++i) {
    const Clip c = moving_square(64, 10, 4 * i);
    EXPECT_LT(max_difference(model.reconstruct(c), from_scratch(c)), 1e-6) << "clip " << i;
  }
  const Clip still(10, moving_square(64, 1, 0).front());  // a robot standing still: one frame ten times
  EXPECT_LT(max_difference(model.reconstruct(still), from_scratch(still)), 1e-6);
  // Each way the weights change, then a clip sharing eight frames with the last one reconstructed: those
  // frames are encoded again with the new weights.
  const std::vector<std::pair<std::string, std::function<void()>>> changes = {
      {"train_step", [&] { model.train_step(moving_square(64, 10, 40)); }},
      {"copy_weights_from", [&] { model.copy_weights_from(other); }},
      {"load_weights", [&] { model.load_weights(ConvLstmAutoencoder(ConvLstmConfig{}, 5).save_weights()); }},
  };
  int start = 16;
  for (const auto& [name, change] : changes) {
    const Clip last = moving_square(64, 10, start), next = moving_square(64, 10, start + 4);
    model.reconstruct(last);
    const Clip before = from_scratch(next);
    change();
    const Clip after = model.reconstruct(next);
    EXPECT_GT(max_difference(after, before), 1e-5) << name << " changed the reconstruction";
    EXPECT_LT(max_difference(after, from_scratch(next)), 1e-6) << name;
    start += 8;
  }
}

TEST(Vae, ReconstructsAFrameAndLearns) {
  VaeBaseline vae(VaeConfig{}, 1);
  const GreyImage frame = moving_square(64, 1, 10).front();
  const GreyImage out = vae.reconstruct(frame);
  EXPECT_EQ(out.width, 64);
  EXPECT_EQ(out.pixels.size(), 64u * 64u);
  const double first = vae.train_step(frame);
  double last = first;
  for (int i = 0; i < 30; ++i) last = vae.train_step(frame);
  EXPECT_LT(last, 0.5 * first) << first << " -> " << last;
  VaeBaseline copy(VaeConfig{}, 2);
  copy.load_weights(vae.save_weights());
  EXPECT_EQ(copy.reconstruct(frame).pixels, vae.reconstruct(frame).pixels);
  EXPECT_THROW(vae.reconstruct(constant(32, 0.5f)), std::invalid_argument);
}

namespace {
/// A ConvLSTM with the default configuration, for the memory.
std::unique_ptr<NoveltyModel> convlstm(std::uint64_t seed = 0) { return std::make_unique<ConvLstmAutoencoder>(ConvLstmConfig{}, seed); }
/// Loads another network's weights (seed 9) into the memory: both twins take them, so it scores the clip with them.
void expect_takes_trained_weights(EpisodicMemory& memory, const Clip& clip) {
  ConvLstmAutoencoder trained(ConvLstmConfig{}, 9);
  memory.load_weights(trained.save_weights());
  EXPECT_EQ(memory.score(clip).reconstruction[3].pixels, trained.reconstruct(clip)[3].pixels);
}
/// A learning memory's configuration, its learner in the caller's thread or in one of its own.
EpisodicMemoryConfig learning(LearnerThread thread = LearnerThread::caller) {
  EpisodicMemoryConfig config;
  config.learning = true;
  config.learner_thread = thread;
  return config;
}
}  // namespace

TEST(EpisodicMemory, ScoresAClipFrameByFrame) {
  EpisodicMemory memory(convlstm());
  const Clip clip = moving_square(64, 10, 0);
  const ClipScore score = memory.score(clip);
  ASSERT_EQ(score.frame_ssim.size(), 10u);
  ASSERT_EQ(score.reconstruction.size(), 10u);
  double sum = 0;
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_NEAR(score.frame_ssim[i], ssim(clip[i], score.reconstruction[i]), 1e-12);
    sum += score.frame_ssim[i];
  }
  EXPECT_NEAR(score.ssim, sum / 10, 1e-12);
  EXPECT_THROW(memory.learn(clip), std::logic_error) << "inference only";
}

TEST(EpisodicMemory, TheInferenceTwinGetsTheLearnersWeightsEveryNFrames) {
  EpisodicMemoryConfig config = learning();
  config.copy_every_frames = 3;
  EpisodicMemory memory(convlstm(4), config);
  const Clip clip = moving_square(64, 10, 0);
  const double before = memory.score(clip).ssim;
  memory.learn(clip);
  memory.learn(clip);
  EXPECT_EQ(memory.frames_since_copy(), 2);
  EXPECT_EQ(memory.score(clip).ssim, before) << "no copy yet";
  memory.learn(clip);
  EXPECT_EQ(memory.frames_since_copy(), 0);
  EXPECT_NE(memory.score(clip).ssim, before) << "copied after the third frame";
}

TEST(EpisodicMemory, RefusedWeightsChangeNeitherTwin) {
  EpisodicMemory memory(convlstm());
  const Clip clip = moving_square(64, 10, 0);
  const double before = memory.score(clip).ssim;
  ConvLstmConfig other;
  other.bottleneck_channels = 8;
  EXPECT_THROW(memory.load_weights(ConvLstmAutoencoder(other).save_weights()), std::invalid_argument);
  EXPECT_EQ(memory.score(clip).ssim, before);
  expect_takes_trained_weights(memory, clip);
}

TEST(EpisodicMemory, ALearnerThreadPublishesWeightsOnlyEveryNFrames) {
  EpisodicMemoryConfig config = learning(LearnerThread::own);
  config.copy_every_frames = 3;
  EpisodicMemory memory(convlstm(4), config);
  const Clip clip = moving_square(64, 10, 0);
  const double before = memory.score(clip).ssim;
  EXPECT_THROW(memory.learn(clip), std::logic_error) << "learning belongs to the learner's thread";
  EXPECT_THROW(memory.learn_async(moving_square(32, 10, 0)), std::invalid_argument) << "refused before queueing";
  EXPECT_THROW(memory.learn_async(moving_square(64, 9, 0)), std::invalid_argument);
  memory.learn_async(clip);
  memory.learn_async(clip);
  memory.wait_for_learner();
  EXPECT_EQ(memory.learner_stats().steps, 2u);
  EXPECT_EQ(memory.learner_stats().copies, 0u);
  EXPECT_EQ(memory.score(clip).ssim, before) << "no copy yet";
  memory.learn_async(clip);
  memory.wait_for_learner();
  EXPECT_EQ(memory.learner_stats().copies, 1u);
  EXPECT_EQ(memory.frames_since_copy(), 0);

  // The same three steps in the caller's thread give the very same weights.
  config.learner_thread = LearnerThread::caller;
  EpisodicMemory lockstep(convlstm(4), config);
  for (int i = 0; i < 3; ++i) lockstep.learn(clip);
  const double after = memory.score(clip).ssim;
  EXPECT_NE(after, before) << "published after the third frame";
  EXPECT_EQ(after, lockstep.score(clip).ssim);
}

TEST(EpisodicMemory, AFullLearnerQueueDropsTheOldestClips) {
  EpisodicMemoryConfig config = learning(LearnerThread::own);
  config.learner_queue = 2;
  EpisodicMemory memory(convlstm(4), config);
  const Clip clip = moving_square(64, 10, 0);
  for (int i = 0; i < 12; ++i) memory.learn_async(clip);  // far faster than a training step
  memory.wait_for_learner();
  const LearnerStats stats = memory.learner_stats();
  EXPECT_EQ(stats.steps + stats.dropped_clips, 12u);
  EXPECT_GE(stats.steps, 2u) << "the last two clips queued are never dropped";
  EXPECT_GE(stats.dropped_clips, 1u) << "twelve clips arrive within one training step";
  // Replacing the weights while the learner runs is safe and lands in both twins.
  for (int i = 0; i < 3; ++i) memory.learn_async(clip);
  expect_takes_trained_weights(memory, clip);
}

TEST(EpisodicMemory, RehearsalMixesTheStoredClipsRoundRobinIntoEachLearningStep) {
  EpisodicMemoryConfig config = learning();
  config.rehearsal_per_step = 1;
  EpisodicMemory memory(convlstm(7), config);
  const Clip learnt = moving_square(64, 10, 0);
  const std::vector<Clip> rehearsal = {moving_square(64, 10, 20), moving_square(64, 10, 40)};
  const std::vector<Clip> held_out = {moving_square(64, 10, 10), moving_square(64, 10, 30)};
  memory.set_rehearsal_clips(rehearsal);
  for (int i = 0; i < 3; ++i) memory.learn(learnt);

  // The same three steps by hand: the learnt clip with rehearsal clips 0, 1, 0, one Adam step each.
  ConvLstmAutoencoder reference(ConvLstmConfig{}, 7);
  for (int i = 0; i < 3; ++i) reference.train_step(std::vector<Clip>{learnt, rehearsal[std::size_t(i % 2)]});
  double expected = 0.0;
  for (const Clip& clip : held_out) expected += score_reconstruction(clip, reference.reconstruct(clip), {}).ssim / 2.0;
  EXPECT_EQ(memory.learner_ssim(held_out), expected);

  // Without rehearsal the learner ends elsewhere.
  EpisodicMemoryConfig plain = config;
  plain.rehearsal_per_step = 0;
  EpisodicMemory forgetful(convlstm(7), plain);
  forgetful.set_rehearsal_clips(rehearsal);
  for (int i = 0; i < 3; ++i) forgetful.learn(learnt);
  EXPECT_NE(forgetful.learner_ssim(held_out), expected);

  EXPECT_THROW(memory.set_rehearsal_clips({moving_square(32, 10, 0)}), std::invalid_argument);
  EXPECT_THROW(memory.learner_ssim({}), std::invalid_argument);
  EXPECT_THROW(reference.train_step(std::vector<Clip>{}), std::invalid_argument);
}
