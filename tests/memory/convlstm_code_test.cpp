// The paper code's network (lstmAE.py) as vemx builds it: Keras' "same" paddings keep every size a
// multiple of 8 whole through the strides, its cost is what its layers' shapes give, and its optimizer
// follows Keras' decay.

#include <gtest/gtest.h>

#include "vemx/memory/models.hpp"

using namespace vemx::memory;

namespace {

/// A bright bar moving one pixel a frame across a dark `size` x `size` frame.
Clip moving_bar(int size, int frames) {
  Clip clip;
  for (int t = 0; t < frames; ++t) {
    GreyImage f{size, size, std::vector<float>(std::size_t(size * size), 0.2f)};
    for (int y = 0; y < size; ++y) f.pixels[std::size_t(y * size + (t + size / 4) % size)] = 0.9f;
    clip.push_back(f);
  }
  return clip;
}

}  // namespace

TEST(CodeConvLstm, ReconstructsEveryFrameAtItsSizeThroughTheStrides) {
  for (int size : {16, 64, 72}) {
    CodeConvLstmAutoencoder model({.frames = 4, .size = size});
    const Clip clip = moving_bar(size, 4);
    const Clip out = model.reconstruct(clip);
    ASSERT_EQ(out.size(), 4u) << size;
    for (const GreyImage& f : out) {
      EXPECT_EQ(f.width, size);
      EXPECT_EQ(f.height, size);
      for (float p : f.pixels) ASSERT_TRUE(p > 0.0f && p < 1.0f) << "the sigmoid output";
    }
  }
}

TEST(CodeConvLstm, ItsCostIsWhatItsLayersShapesGive) {
  // Per 64-px frame: conv1 16x16x128x121, conv2 8x8x64x128x25, the ConvLSTMs' gates 8x8x9x4 (64x128 + 32x96 +
  // 64x96), deconv1 8x8x64x64x25, deconv2 16x16x64x128x121, the output 64x64x128x121 multiply-adds.
  const double mac = 16 * 16 * 128 * 121.0 + 8 * 8 * 64 * 128 * 25.0 + 8 * 8 * 9 * 4 * (64 * 128 + 32 * 96 + 64 * 96.0) + 8 * 8 * 64 * 64 * 25.0 +
                     16 * 16 * 64 * 128 * 121.0 + 64 * 64 * 128 * 121.0;
  EXPECT_DOUBLE_EQ(CodeConvLstmAutoencoder().forward_gflop(), 2 * 10 * mac / 1e9);
  EXPECT_NEAR(CodeConvLstmAutoencoder().forward_gflop(), 7.62, 0.01);
  // Weights and biases: conv1 15616, conv2 204864, the ConvLSTMs 295168, 110720 and 221440, deconv1 102464,
  // deconv2 991360, the output 15489, and the seven LayerNorms' 1088.
  EXPECT_EQ(CodeConvLstmAutoencoder().parameter_count(), 1'958'209u);
}

TEST(CodeConvLstm, LearnsAClipAndDecaysItsRateAsKerasDoes) {
  const Clip clip = moving_bar(16, 4);
  // Without decay the loss keeps falling; with a decay of 1e9 the first step trains at the full rate and every
  // later one at 1e-9 of it or less, so the weights barely move after it.
  CodeConvLstmAutoencoder plain({.frames = 4, .size = 16, .learning_rate_decay = 0.0}, 5);
  CodeConvLstmAutoencoder decayed({.frames = 4, .size = 16, .learning_rate_decay = 1e9}, 5);
  std::vector<double> plain_loss, decayed_loss;
  for (int step = 0; step < 12; ++step) {
    plain_loss.push_back(plain.learn({clip}));
    decayed_loss.push_back(decayed.learn({clip}));
  }
  EXPECT_DOUBLE_EQ(plain_loss[0], decayed_loss[0]) << "the same seed, the same first step";
  EXPECT_DOUBLE_EQ(plain_loss[1], decayed_loss[1]) << "step 0 trains at the full rate either way";
  EXPECT_LT(plain_loss[11], 0.8 * plain_loss[1]);
  EXPECT_NEAR(decayed_loss[11], decayed_loss[1], 1e-6 * decayed_loss[1]);
}
