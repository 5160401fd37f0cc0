// The paper's published code's network (lstmAE.py: encoder_model, decoder_model, get_func_model), layer for
// layer in LibTorch ops: Keras' "same" paddings, ConvLSTM2D's gates (i, f, c, o; hard sigmoid; the forget
// gate's bias starting at 1), LayerNormalization over each pixel's channels, no ReLU anywhere.

#include <stdexcept>

#include "torch_common.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"

namespace vemx::memory {

namespace {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

/// Keras' hard_sigmoid: clip(0.2 x + 0.5, 0, 1), ConvLSTM2D's recurrent activation.
torch::Tensor hard_sigmoid(const torch::Tensor& x) { return torch::clamp(0.2 * x + 0.5, 0.0, 1.0); }

/// One ConvLSTM2D layer (3x3, "same", return_sequences): the four gates from one convolution over the input
/// and the hidden state.
struct CellImpl : nn::Module {
  CellImpl(int in, int channels) : hidden(channels) {
    gates = register_module("gates", nn::Conv2d(nn::Conv2dOptions(in + hidden, 4 * hidden, 3).padding(1)));
    torch::NoGradGuard no_grad;
    gates->bias.zero_();
    gates->bias.narrow(0, hidden, hidden).fill_(1.0);  // Keras' unit_forget_bias
  }
  /// x: [N, T, C, H, W] -> the hidden states [N, T, hidden, H, W].
  torch::Tensor forward(const torch::Tensor& x) {
    const std::int64_t n = x.size(0), steps = x.size(1), h = x.size(3), w = x.size(4);
    torch::Tensor state = torch::zeros({n, hidden, h, w}), cell = torch::zeros({n, hidden, h, w});
    std::vector<torch::Tensor> out;
    for (std::int64_t t = 0; t < steps; ++t) {
      const std::vector<torch::Tensor> g = gates(torch::cat({x.select(1, t), state}, 1)).chunk(4, 1);
      cell = hard_sigmoid(g[1]) * cell + hard_sigmoid(g[0]) * torch::tanh(g[2]);
      state = hard_sigmoid(g[3]) * torch::tanh(cell);
      out.push_back(state);
    }
    return torch::stack(out, 1);
  }
  int hidden;
  nn::Conv2d gates{nullptr};
};
TORCH_MODULE(Cell);

struct CodeNetworkImpl : nn::Module {
  explicit CodeNetworkImpl(const CodeConvLstmConfig& c) : config(c) {
    conv1 = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(1, 128, 11).stride(4)));
    norm1 = register_module("norm1", detail::ChannelNorm(128));
    conv2 = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(128, 64, 5).stride(2)));
    norm2 = register_module("norm2", detail::ChannelNorm(64));
    lstm1 = register_module("lstm1", Cell(64, 64));
    norm3 = register_module("norm3", detail::ChannelNorm(64));
    lstm2 = register_module("lstm2", Cell(64, 32));
    norm4 = register_module("norm4", detail::ChannelNorm(32));
    lstm3 = register_module("lstm3", Cell(32, 64));
    norm5 = register_module("norm5", detail::ChannelNorm(64));
    deconv1 = register_module("deconv1", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(64, 64, 5).stride(2).padding(2).output_padding(1)));
    norm6 = register_module("norm6", detail::ChannelNorm(64));
    deconv2 = register_module("deconv2", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(64, 128, 11).stride(4).padding(4).output_padding(1)));
    norm7 = register_module("norm7", detail::ChannelNorm(128));
    out = register_module("out", nn::Conv2d(nn::Conv2dOptions(128, 1, 11).padding(5)));
  }

  /// [N * T, C, H, W] <-> [N, T, C, H, W] around the ConvLSTMs.
  static torch::Tensor sequences(const torch::Tensor& frames, std::int64_t n) {
    return frames.view({n, frames.size(0) / n, frames.size(1), frames.size(2), frames.size(3)});
  }
  static torch::Tensor frames_of(const torch::Tensor& seq) { return seq.reshape({seq.size(0) * seq.size(1), seq.size(2), seq.size(3), seq.size(4)}); }

  /// x: [N, T, 1, S, S] -> its reconstruction, the same shape.
  torch::Tensor forward(const torch::Tensor& x) {
    const std::int64_t n = x.size(0);
    // Keras' "same" for a stride s and kernel k pads k - s in all (S a multiple of 8): the odd pixel after.
    torch::Tensor h = norm1(conv1(F::pad(frames_of(x), F::PadFuncOptions({3, 4, 3, 4}))));
    h = norm2(conv2(F::pad(h, F::PadFuncOptions({1, 2, 1, 2}))));
    h = sequences(norm3(frames_of(lstm1(sequences(h, n)))), n);
    h = sequences(norm4(frames_of(lstm2(h))), n);
    h = norm5(frames_of(lstm3(h)));
    h = norm7(deconv2(norm6(deconv1(h))));
    return sequences(torch::sigmoid(out(h)), n);
  }

  /// Multiply-adds of one frame's forward pass.
  double mac_per_frame() const {
    const double s = config.size, p4 = (s / 4) * (s / 4), p8 = (s / 8) * (s / 8);
    const double convs = p4 * 128 * 121 + p8 * 64 * 128 * 25;
    const double lstms = p8 * 9 * (4.0 * 64 * (64 + 64) + 4.0 * 32 * (64 + 32) + 4.0 * 64 * (32 + 64));
    const double decoder = p8 * 64 * 64 * 25 + p4 * 64 * 128 * 121 + s * s * 128 * 121;
    return convs + lstms + decoder;
  }

  CodeConvLstmConfig config;
  nn::Conv2d conv1{nullptr}, conv2{nullptr}, out{nullptr};
  nn::ConvTranspose2d deconv1{nullptr}, deconv2{nullptr};
  Cell lstm1{nullptr}, lstm2{nullptr}, lstm3{nullptr};
  detail::ChannelNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr}, norm4{nullptr}, norm5{nullptr}, norm6{nullptr}, norm7{nullptr};
};
TORCH_MODULE(CodeNetwork);

}  // namespace

struct CodeConvLstmAutoencoder::Impl : detail::ModelState<CodeConvLstmConfig, CodeNetwork> {
  Impl(const CodeConvLstmConfig& c, std::uint64_t s) : ModelState(c, s, torch::optim::AdamOptions(c.learning_rate).eps(c.adam_epsilon)) {}
  std::int64_t steps = 0;  ///< this model's Adam steps, for the decay (a loaded model starts again at 0)

  /// Clips as [N, T, 1, S, S].
  torch::Tensor input(const std::vector<Clip>& clips) const {
    std::vector<torch::Tensor> batch;
    for (const Clip& clip : clips) batch.push_back(detail::clip_to_tensor(clip, config.frames, config.size));
    return torch::stack(batch, 0);
  }
};

CodeConvLstmAutoencoder::CodeConvLstmAutoencoder(CodeConvLstmConfig config, std::uint64_t seed)
    : TorchModelOf(kArchitecture, config, seed), impl_(std::make_unique<Impl>(this->config(), seed)) {}
CodeConvLstmAutoencoder::~CodeConvLstmAutoencoder() = default;

Clip CodeConvLstmAutoencoder::reconstruct(const Clip& clip) {
  const torch::Tensor x = impl_->input({clip});
  torch::NoGradGuard no_grad;
  return detail::tensor_to_frames(impl_->network->forward(x).squeeze(0));
}

double CodeConvLstmAutoencoder::learn(const std::vector<Clip>& clips) {
  require(!clips.empty(), "clips", "a training step needs at least one clip");
  const torch::Tensor x = impl_->input(clips);
  const double rate = impl_->config.learning_rate / (1.0 + impl_->config.learning_rate_decay * double(impl_->steps));
  for (auto& group : impl_->optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(rate);
  impl_->optimizer.zero_grad();
  const torch::Tensor loss = torch::mse_loss(impl_->network->forward(x), x);
  loss.backward();
  impl_->optimizer.step();
  ++impl_->steps;
  return loss.item<double>();
}

double CodeConvLstmAutoencoder::forward_gflop() const { return 2.0 * impl_->network->mac_per_frame() * impl_->config.frames / 1e9; }
ClipScore CodeConvLstmAutoencoder::score(const Clip& clip, const SsimConfig& ssim) { return score_reconstruction(clip, reconstruct(clip), ssim); }
torch::nn::Module& CodeConvLstmAutoencoder::module() const { return *impl_->network; }

}  // namespace vemx::memory
