// The NoveltyModel interface and the registry: every architecture through the same calls.

#include <gtest/gtest.h>

#include <set>

#include "../support/refusal.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/episodic_memory.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/memory/novelty_model.hpp"

using namespace vemx::memory;
using vemx::test::refusal;

namespace {

/// A clip of `frames` frames with a bright square moving across a dark background.
Clip moving(int size, int frames) {
  Clip clip;
  for (int t = 0; t < frames; ++t) {
    GreyImage f{size, size, std::vector<float>(std::size_t(size * size), 0.2f)};
    for (int y = size / 4; y < size / 2; ++y)
      for (int x = 2 * t; x < 2 * t + size / 4; ++x) f.pixels[std::size_t(y * size + (x % size))] = 0.9f;
    clip.push_back(f);
  }
  return clip;
}

Clip clip_for(const NoveltyModel& m) { return moving(m.frame_width(), m.frames_per_clip()); }

}  // namespace

TEST(Registry, KnowsTheConvLstmThePaperCodesNetworkAndTheVaeByName) {
  const NoveltyModelRegistry& r = novelty_models();
  EXPECT_EQ(r.architectures(), (std::vector<std::string>{"convlstm", "convlstm_code", "vae"}));
  ASSERT_NE(r.find("convlstm"), nullptr);
  EXPECT_TRUE(r.find("convlstm")->learns_online);
  EXPECT_TRUE(r.at("convlstm_code").learns_online);
  EXPECT_FALSE(r.at("vae").learns_online) << "the paper trained its CVAE offline only";
  EXPECT_EQ(r.find("transformer"), nullptr);
  EXPECT_TRUE(is_architecture("vae"));
  EXPECT_FALSE(is_architecture(""));
  try {
    r.at("transformer");
    FAIL();
  } catch (const vemx::InvalidArgument& e) {
    EXPECT_EQ(e.field(), "architecture");
    EXPECT_STREQ(e.what(), "architecture: 'transformer' is none of convlstm, convlstm_code, vae");
  }
}

TEST(Registry, EachArchitecturesKeysAreItsModelsHyperparametersWithTheirDefaults) {
  for (const std::string& name : novelty_models().architectures()) {
    const Architecture& a = novelty_models().at(name);
    const nlohmann::json made = novelty_models().create(name)->hyperparameters();
    std::set<std::string> keys;
    for (const Hyperparameter& h : a.hyperparameters) {
      keys.insert(h.key);
      ASSERT_TRUE(made.contains(h.key)) << name << "." << h.key;
      EXPECT_EQ(made[h.key], nlohmann::json::parse(h.default_value)) << name << "." << h.key << ": the documented default is the model's";
      EXPECT_TRUE(h.type == "int" || h.type == "double" || h.type == "bool") << h.type;
      EXPECT_FALSE(h.doc.empty()) << name << "." << h.key;
    }
    EXPECT_EQ(keys.size(), made.size()) << name << ": one key per hyperparameter";
  }
  EXPECT_EQ(novelty_models().at("convlstm").hyperparameters.front(), (Hyperparameter{"frames", "int", "10", "", "[1, 1000]", "frames per clip"}));
}

TEST(Registry, MakesModelsFromAManifestsHyperparameters) {
  const auto vae = novelty_models().create("vae", {{"size", 32}, {"latent", 10}});
  EXPECT_EQ(vae->architecture(), "vae");
  EXPECT_EQ(vae->frames_per_clip(), 1);
  EXPECT_EQ(vae->frame_width(), 32);
  EXPECT_EQ(vae->hyperparameters()["latent"], 10);
  const ClipShape shape = novelty_models().at("convlstm").clip_shape({{"frames", 5}, {"size", 100}});
  EXPECT_EQ(shape.frames, 5);
  EXPECT_EQ(shape.width, 100) << "read without the range checks";
  EXPECT_EQ(refusal([] { novelty_models().create("convlstm", {{"size", 100}}); }), "size: must be a multiple of 8");
  EXPECT_EQ(refusal([] { novelty_models().create("vae", {{"size", "big"}}); }), "hyperparameters.size: wrong type");
  EXPECT_EQ(refusal([] { novelty_models().at("vae").clip_shape({{"size", "64"}}); }), "hyperparameters.size: wrong type");
  EXPECT_EQ(refusal([] { novelty_models().create("rnn"); }), "architecture: 'rnn' is none of convlstm, convlstm_code, vae");
  EXPECT_EQ(refusal([] { novelty_models().create("convlstm_code", {{"size", 60}}); }), "size: must be a multiple of 8");
  EXPECT_EQ(refusal([] { novelty_models().create("convlstm_code", {{"learning_rate_decay", -1}}); }), "learning_rate_decay: must not be negative");
}

TEST(Registry, ChecksAndLoadsCheckpointsOfEveryArchitecture) {
  for (const std::string& name : novelty_models().architectures()) {
    const auto trained = novelty_models().create(name, nlohmann::json::object(), 3);
    const std::vector<char> weights = trained->save_weights();
    EXPECT_NO_THROW(novelty_models().check(name, trained->hyperparameters(), weights)) << name;
    const auto loaded = novelty_models().load(name, trained->hyperparameters(), weights);
    const Clip clip = clip_for(*loaded);
    EXPECT_EQ(loaded->score(clip).reconstruction.back().pixels, trained->score(clip).reconstruction.back().pixels) << name;
    for (const std::string& other : novelty_models().architectures()) {
      if (other == name) continue;
      try {
        novelty_models().check(other, nlohmann::json::object(), weights);
        FAIL() << name << " weights accepted as " << other;
      } catch (const vemx::IncompatibleModel& e) {
        EXPECT_EQ(e.field(), other + " weights") << e.what();
      }
    }
    try {
      novelty_models().check(name, nlohmann::json::object(), {'n', 'o'});
      FAIL();
    } catch (const vemx::IncompatibleModel& e) {
      EXPECT_NE(std::string(e.what()).find("not a readable archive"), std::string::npos) << e.what();
    }
  }
}

TEST(NoveltyModel, EveryArchitectureScoresItsClipFrameByFrame) {
  for (const std::string& name : novelty_models().architectures()) {
    const auto model = novelty_models().create(name);
    const Clip clip = clip_for(*model);
    const ClipScore s = model->score(clip);
    ASSERT_EQ(s.frame_ssim.size(), clip.size()) << name;
    ASSERT_EQ(s.reconstruction.size(), clip.size()) << name;
    double sum = 0;
    for (std::size_t i = 0; i < clip.size(); ++i) {
      EXPECT_NEAR(s.frame_ssim[i], ssim(clip[i], s.reconstruction[i]), 1e-12);
      sum += s.frame_ssim[i];
    }
    EXPECT_NEAR(s.ssim, sum / double(clip.size()), 1e-12);
    EXPECT_NE(model->score(clip, {.mode = SsimMode::skimage}).ssim, s.ssim) << "the SSIM mode asked for";
    try {
      model->score(moving(model->frame_width(), model->frames_per_clip() + 1));
      FAIL() << name << " took a clip one frame too long";
    } catch (const vemx::InvalidArgument& e) {
      EXPECT_EQ(e.field(), "clip") << e.what();
    }
    EXPECT_THROW(model->score(moving(model->frame_width() / 2, model->frames_per_clip())), vemx::InvalidArgument) << name;
  }
}

TEST(NoveltyModel, EveryArchitectureLearnsClonesAndCopiesWeights) {
  for (const std::string& name : novelty_models().architectures()) {
    const auto model = novelty_models().create(name, {{"learning_rate", 1e-3}}, 1);
    const Clip clip = clip_for(*model);
    const auto twin = model->clone();
    EXPECT_EQ(twin->architecture(), name);
    EXPECT_EQ(twin->hyperparameters(), model->hyperparameters());
    EXPECT_EQ(twin->score(clip).ssim, model->score(clip).ssim) << name << ": a clone has the same weights";
    const double first = model->learn({clip});
    for (int i = 0; i < 5; ++i) model->learn({clip, clip});
    EXPECT_LT(model->learn({clip}), first) << name;
    EXPECT_NE(twin->score(clip).ssim, model->score(clip).ssim) << name << ": the clone's weights are its own";
    twin->copy_weights_from(*model);
    EXPECT_EQ(twin->score(clip).ssim, model->score(clip).ssim) << name;
    EXPECT_THROW(model->learn({}), vemx::InvalidArgument) << name;
    for (const std::string& other : novelty_models().architectures()) {
      if (other == name) continue;
      EXPECT_THROW(twin->copy_weights_from(*novelty_models().create(other)), vemx::IncompatibleModel);
    }
  }
}

TEST(NoveltyModel, CheckingWeightsChangesNothingAndRefusesAsLoadingDoes) {
  ConvLstmConfig small;
  small.lstm_channels = 32;
  ConvLstmAutoencoder model(ConvLstmConfig{}, 5), other(small);
  const Clip clip = moving(64, 10);
  const double before = model.score(clip).ssim;
  EXPECT_NO_THROW(model.check_weights(ConvLstmAutoencoder(ConvLstmConfig{}, 6).save_weights()));
  EXPECT_EQ(model.score(clip).ssim, before) << "checked, not loaded";
  const std::string checked = refusal([&] { model.check_weights(other.save_weights()); });
  EXPECT_EQ(checked, refusal([&] { model.load_weights(other.save_weights()); }));
  EXPECT_NE(checked.find("convlstm weights: tensor 'lstm1.gates.weight' has shape [128, 96, 3, 3], the model needs [192, 112, 3, 3]"),
            std::string::npos)
      << checked;
  EXPECT_EQ(model.tensors(), novelty_models().default_tensors("convlstm")) << "the default ConvLSTM's named parameters";
}

TEST(EpisodicMemory, TwinsOfAnyArchitecture) {
  EpisodicMemoryConfig config;
  config.learning = true;
  config.copy_every_frames = 2;
  EpisodicMemory memory(novelty_models().create("vae", {{"learning_rate", 1e-3}}, 2), config);
  EXPECT_EQ(memory.architecture(), "vae");
  EXPECT_EQ(memory.clip_shape().frames, 1);
  const Clip clip = moving(64, 1);
  const double before = memory.score(clip).ssim;
  memory.learn(clip);
  EXPECT_EQ(memory.score(clip).ssim, before) << "no copy yet";
  memory.learn(clip);
  EXPECT_NE(memory.score(clip).ssim, before) << "copied after the second step";
  EXPECT_THROW(memory.learn(moving(64, 2)), vemx::InvalidArgument);
  EXPECT_THROW(memory.check_weights(ConvLstmAutoencoder().save_weights()), vemx::IncompatibleModel);
  EXPECT_NO_THROW(memory.check_weights(VaeBaseline().save_weights()));
  EXPECT_EQ(refusal([] { EpisodicMemory(nullptr); }), "model: an episodic memory needs a model");
}
