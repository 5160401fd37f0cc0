#include <gtest/gtest.h>

#include <functional>

#include <nlohmann/json.hpp>

#include "../support/refusal.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"

using namespace vemx::memory;

namespace {

using vemx::test::refusal;

}  // namespace

TEST(Hyperparameters, TheConvLstmsRoundTripThroughTheManifestUnderTheirNames) {
  ConvLstmConfig c;  // every field away from its default
  c.frames = 12;
  c.size = 128;
  c.layer_norm = false;
  c.encoder_channels = 32;
  c.lstm_channels = 40;
  c.bottleneck_channels = 16;
  c.learning_rate = 3e-4;
  const nlohmann::json j = hyperparameters_json(c);
  EXPECT_EQ(j, nlohmann::json::parse(R"({"frames": 12, "size": 128, "layer_norm": false, "encoder_channels": 32, "lstm_channels": 40,
                                         "bottleneck_channels": 16, "learning_rate": 3e-4})"))
      << "the manifest's names, one per field, each from its own member";
  const ConvLstmConfig back = convlstm_config_from_json(j);
  EXPECT_EQ(back.frames, 12);
  EXPECT_EQ(back.size, 128);
  EXPECT_FALSE(back.layer_norm);
  EXPECT_EQ(back.encoder_channels, 32);
  EXPECT_EQ(back.lstm_channels, 40);
  EXPECT_EQ(back.bottleneck_channels, 16);
  EXPECT_EQ(back.learning_rate, 3e-4);
  const ConvLstmConfig partial = convlstm_config_from_json(nlohmann::json{{"frames", 5}});
  EXPECT_EQ(partial.frames, 5);
  EXPECT_EQ(partial.size, ConvLstmConfig{}.size) << "a missing field keeps its default";
  EXPECT_EQ(refusal([] { convlstm_config_from_json(nlohmann::json{{"size", "big"}}); }), "hyperparameters.size: wrong type");
  EXPECT_EQ(refusal([] { convlstm_config_from_json(nlohmann::json::array()); }), "hyperparameters: must be an object");
}

TEST(Hyperparameters, TheVaesRoundTripThroughTheManifestUnderTheirNames) {
  VaeConfig c;
  c.size = 32;
  c.latent = 100;
  c.mse_weight = 500.0;
  c.learning_rate = 1e-3;
  const nlohmann::json j = hyperparameters_json(c);
  EXPECT_EQ(j, nlohmann::json::parse(R"({"size": 32, "latent": 100, "mse_weight": 500.0, "learning_rate": 1e-3})"));
  const VaeConfig back = vae_config_from_json(j);
  EXPECT_EQ(back.size, 32);
  EXPECT_EQ(back.latent, 100);
  EXPECT_EQ(back.mse_weight, 500.0);
  EXPECT_EQ(back.learning_rate, 1e-3);
}

TEST(Hyperparameters, RangesComeFromTheFieldListsAndTheSizeRuleBesideThem) {
  ConvLstmConfig c;
  EXPECT_EQ(refusal([&] { validate(c); }), "accepted");
  c.frames = 0;
  EXPECT_EQ(refusal([&] { validate(c); }), "frames: must be in [1, 1000]");
  c = {};
  c.size = 2048;
  EXPECT_EQ(refusal([&] { validate(c); }), "size: must be in [16, 1024] px");
  c.size = 100;
  EXPECT_EQ(refusal([&] { validate(c); }), "size: must be a multiple of 8");
  c = {};
  c.bottleneck_channels = 0;
  EXPECT_EQ(refusal([&] { ConvLstmAutoencoder model(c); }), "bottleneck_channels: must be at least 1") << "the model checks it too";
  c = {};
  c.learning_rate = 0;
  EXPECT_EQ(refusal([&] { validate(c); }), "learning_rate: must be positive");
  VaeConfig v;
  v.size = 72;
  EXPECT_EQ(refusal([&] { validate(v); }), "size: must be a multiple of 16");
  v = {};
  v.latent = 0;
  EXPECT_EQ(refusal([&] { VaeBaseline model(v); }), "latent: must be at least 1");
}
