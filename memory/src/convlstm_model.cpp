#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "kernels.hpp"
#include "torch_common.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"

namespace vemx::memory {

namespace {

using detail::ChannelNorm;
namespace nn = torch::nn;

/// The hidden state's share of a ConvLSTM's recurrence and the LSTM update, step by step over raw buffers,
/// as one autograd function: per step one matrix product over the im2col rows of the previous hidden
/// state and one hand-written gate update (kernels.hpp), instead of a convolution and a dozen small torch
/// ops, each costing more in dispatch than in arithmetic at this size. Everything is channels-last.
struct HiddenRecurrence : torch::autograd::Function<HiddenRecurrence> {
  /// from_input [T, 4C, H, W]: the gates' pre-activations from the input, bias included; hidden_weight
  /// [k * k * C, 4C]: the hidden state's share of the gate convolution, by im2col row (ky, kx, channel).
  /// Returns the hidden states [T, C, H, W] from a zero state.
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& from_input, const torch::Tensor& hidden_weight,
                               std::int64_t kernel) {
    const auto T = from_input.size(0), G = from_input.size(1), H = from_input.size(2), W = from_input.size(3), P = H * W;
    const int C = int(G / 4);
    const auto K = hidden_weight.size(0);
    // The input's share to start from, then the activations the backward pass needs.
    const auto gates = from_input.contiguous(torch::MemoryFormat::ChannelsLast).permute({0, 2, 3, 1}).reshape({T, P, G}).clone();
    const auto cells = torch::empty({T, P, C});
    const auto hidden = torch::empty({T, C, H, W}, torch::TensorOptions().memory_format(torch::MemoryFormat::ChannelsLast));
    const auto columns = torch::empty({P, K});
    float *g = gates.data_ptr<float>(), *c = cells.data_ptr<float>(), *h = hidden.data_ptr<float>(), *col = columns.data_ptr<float>();
    const float* w = hidden_weight.data_ptr<float>();
    for (std::int64_t t = 0; t < T; ++t) {
      if (t > 0) {  // the zero state adds nothing at t = 0
        kernels::im2col(h + (t - 1) * P * C, int(H), int(W), C, int(kernel), col);
        kernels::matmul(false, false, P, G, K, col, w, 1.0f, g + t * P * G);
      }
      kernels::lstm_update(g + t * P * G, t > 0 ? c + (t - 1) * P * C : nullptr, c + t * P * C, h + t * P * C, P, C);
    }
    ctx->save_for_backward({gates, cells, hidden, hidden_weight});
    ctx->saved_data["kernel"] = kernel;
    return hidden;
  }

  /// Back through the steps: the update's gradient by hand, then the hidden state's share of it through the
  /// transposed product (col2im) and the weight's through the product with the im2col rows.
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &gates = saved[0], &cells = saved[1], &hidden = saved[2], &hidden_weight = saved[3];
    const int kernel = int(ctx->saved_data["kernel"].toInt());
    const auto T = hidden.size(0), C = hidden.size(1), H = hidden.size(2), W = hidden.size(3), P = H * W, G = 4 * C, K = hidden_weight.size(0);
    const auto output_grad = grads[0].contiguous(torch::MemoryFormat::ChannelsLast);
    const auto gates_grad = torch::empty({T, G, H, W}, torch::TensorOptions().memory_format(torch::MemoryFormat::ChannelsLast));
    const auto weight_grad = torch::zeros_like(hidden_weight);
    const auto cell_grad = torch::zeros({P, C}), recurrent_grad = torch::empty({P, C});
    const auto columns = torch::empty({P, K}), columns_grad = torch::empty({P, K});
    const float *g = gates.data_ptr<float>(), *c = cells.data_ptr<float>(), *h = hidden.data_ptr<float>(), *w = hidden_weight.data_ptr<float>(),
                *dy = output_grad.data_ptr<float>();
    float *dg = gates_grad.data_ptr<float>(), *dw = weight_grad.data_ptr<float>(), *dc = cell_grad.data_ptr<float>(),
          *dh = recurrent_grad.data_ptr<float>(), *col = columns.data_ptr<float>(), *dcol = columns_grad.data_ptr<float>();
    for (std::int64_t t = T - 1; t >= 0; --t) {
      kernels::lstm_update_backward(g + t * P * G, t > 0 ? c + (t - 1) * P * C : nullptr, c + t * P * C, dy + t * P * C, t < T - 1 ? dh : nullptr, dc,
                                    dg + t * P * G, P, int(C));
      if (t == 0) break;
      kernels::im2col(h + (t - 1) * P * C, int(H), int(W), int(C), kernel, col);
      kernels::matmul(true, false, K, G, P, col, dg + t * P * G, 1.0f, dw);
      kernels::matmul(false, true, P, K, G, dg + t * P * G, w, 0.0f, dcol);
      kernels::col2im(dcol, int(H), int(W), int(C), kernel, dh);
    }
    return {gates_grad, weight_grad, torch::Tensor()};
  }
};

/// A convolutional LSTM cell (Shi et al. 2015): all four gates from one convolution over [input, hidden].
struct ConvLstmCellImpl : nn::Module {
  ConvLstmCellImpl(int in, int hidden, int kernel_size)
      : input_channels(in),
        hidden_channels(hidden),
        kernel(kernel_size),
        padding(kernel_size / 2),
        gates(register_module("gates", nn::Conv2d(nn::Conv2dOptions(in + hidden, 4 * hidden, kernel_size).padding(kernel_size / 2)))) {}

  /// One step as the cell is written: the gate convolution over [input, hidden].
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x, const torch::Tensor& h, const torch::Tensor& c) {
    return update(gates(torch::cat({x, h}, 1)), c);
  }

  /// The whole sequence x [T, in, H, W] from a zero state, to the hidden states [T, hidden, H, W]. The gate
  /// convolution is linear in [input, hidden], so it splits into the input's share, which does not depend
  /// on the recurrence and runs for all T steps in one batched call, and the hidden state's share, the only
  /// sequential work (HiddenRecurrence). The same function as T calls of forward(); the weights stay one tensor.
  torch::Tensor sequence(const torch::Tensor& x) { return recurrence(input_share(x)); }

  /// The input's share of the gates' pre-activations, bias included: x [T, in, H, W] -> [T, 4C, H, W], each
  /// step from its own input alone.
  torch::Tensor input_share(const torch::Tensor& x) { return torch::conv2d(x, gates->weight.narrow(1, 0, input_channels), gates->bias, 1, padding); }

  /// The hidden states [T, C, H, W] from a zero state, given the input's share of every step (input_share).
  torch::Tensor recurrence(const torch::Tensor& from_input) {
    // [4C, C, k, k] -> [k, k, C, 4C]: rows in im2col's (ky, kx, channel) order, a column per gate channel.
    const auto hidden_weight =
        gates->weight.narrow(1, input_channels, hidden_channels).permute({2, 3, 1, 0}).reshape({-1, 4 * hidden_channels}).contiguous();
    return HiddenRecurrence::apply(from_input, hidden_weight, kernel);
  }

  /// The LSTM update from the gates' pre-activations; an undefined `c` is the zero state.
  static std::pair<torch::Tensor, torch::Tensor> update(const torch::Tensor& gate_sums, const torch::Tensor& c) {
    const auto g = gate_sums.chunk(4, 1);
    const auto i = torch::sigmoid(g[0]), f = torch::sigmoid(g[1]), o = torch::sigmoid(g[2]), candidate = torch::tanh(g[3]);
    const auto c_next = c.defined() ? f * c + i * candidate : i * candidate;
    return {o * torch::tanh(c_next), c_next};
  }

  int input_channels, hidden_channels, kernel, padding;
  nn::Conv2d gates;
};
TORCH_MODULE(ConvLstmCell);

struct Layer {
  const char* name;
  double mac_per_frame;
};

/// Encoder: three halvings to size/8; temporal encoder-decoder: three ConvLSTMs with a bottleneck;
/// decoder: three doublings back to full size, the last one producing the frame through a sigmoid.
struct NetworkImpl : nn::Module {
  explicit NetworkImpl(const ConvLstmConfig& c) : config(c) {
    const int e = c.encoder_channels, l = c.lstm_channels, b = c.bottleneck_channels;
    // The first layer sees the frame as 2x2 blocks (pixel unshuffle: 4 channels at half size), which the
    // convolution kernels handle far better than a single input channel.
    enc1 = register_module("enc1", nn::Conv2d(nn::Conv2dOptions(4, 32, 3).padding(1)));
    enc2 = register_module("enc2", nn::Conv2d(nn::Conv2dOptions(32, e, 3).stride(2).padding(1)));
    enc3 = register_module("enc3", nn::Conv2d(nn::Conv2dOptions(e, e, 3).stride(2).padding(1)));
    lstm1 = register_module("lstm1", ConvLstmCell(e, l, 3));
    lstm2 = register_module("lstm2", ConvLstmCell(l, b, 3));
    lstm3 = register_module("lstm3", ConvLstmCell(b, l, 3));
    // Upsampling by sub-pixel convolution (a 3x3 convolution to 4x the channels, then pixel shuffle): the
    // same job as a stride-2 transposed convolution, but through the fast convolution kernels.
    dec1 = register_module("dec1", nn::Conv2d(nn::Conv2dOptions(l, 4 * e, 3).padding(1)));
    dec2 = register_module("dec2", nn::Conv2d(nn::Conv2dOptions(e, 4 * 32, 3).padding(1)));
    // The last upsampling writes the frame itself: 4 channels at half size, shuffled into one at full size.
    out = register_module("out", nn::Conv2d(nn::Conv2dOptions(32, 4, 3).padding(1)));
    if (c.layer_norm) {
      const int channels[] = {32, e, e, l, b, l, e, 32};
      for (int i = 0; i < 8; ++i) norms.push_back(register_module("norm" + std::to_string(i + 1), ChannelNorm(channels[i])));
    }
    const double s = c.size;
    auto px = [&](double d) { return (s / d) * (s / d); };
    layers = {{"enc1", px(2) * 32 * 4 * 9},           {"enc2", px(4) * e * 32 * 9},           {"enc3", px(8) * e * e * 9},
              {"lstm1", px(8) * 4 * l * (e + l) * 9}, {"lstm2", px(8) * 4 * b * (l + b) * 9}, {"lstm3", px(8) * 4 * l * (b + l) * 9},
              {"dec1", px(8) * l * 4 * e * 9},        {"dec2", px(4) * e * 4 * 32 * 9},       {"out", px(2) * 32 * 4 * 9}};
    seconds.assign(layers.size(), 0.0);
  }

  /// LayerNorm i where the model has them, then a ReLU where `relu`: the hand-written fused kernel, or
  /// torch's own ops on the reference path.
  torch::Tensor norm(int i, const torch::Tensor& x, bool relu = false) {
    if (!config.layer_norm) return relu ? torch::relu(x) : x;
    if (!reference) return norms[std::size_t(i)]->fused(x, relu);
    const auto y = norms[std::size_t(i)]->forward(x);
    return relu ? torch::relu(y) : y;
  }

  /// Sub-pixel upsampling by 2 (`conv`, a pixel shuffle) with LayerNorm i and a ReLU. The fast path
  /// reorders the convolution's output channels, its weights permuted on the fly, so that the pixel shuffle
  /// folds into the norm's pass (ChannelNormImpl::fused).
  torch::Tensor upsample(int i, nn::Conv2d& conv, const torch::Tensor& x) {
    if (reference || !config.layer_norm) return norm(i, torch::pixel_shuffle(conv->forward(x), 2), true);
    const auto& w = conv->weight;
    const auto channels = w.size(0) / 4;
    // pixel_shuffle's channel order (channel, dy, dx) -> (dy, dx, channel)
    const auto weight = w.view({channels, 4, -1}).transpose(0, 1).reshape(w.sizes());
    const auto bias = conv->bias.view({channels, 4}).t().reshape({-1});
    return norms[std::size_t(i)]->fused(torch::conv2d(x, weight, bias, 1, w.size(3) / 2), true, 2);
  }

  template <typename F>
  torch::Tensor timed(int layer, F&& f) {
    if (!profiling) return f();
    const auto start = std::chrono::steady_clock::now();
    torch::Tensor r = f();
    seconds[std::size_t(layer)] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  }

  /// clip: [T, 1, S, S] -> reconstruction [T, 1, S, S]. Spatial layers take all frames as one batch.
  torch::Tensor forward(const torch::Tensor& clip) {
    if (reference) return decode(stepwise_recurrence(encode(clip)));
    return from_gates(first_gates(clip));
  }

  /// The encoder: frames [T, 1, S, S] -> features [T, e, S/8, S/8], each frame's from that frame alone.
  torch::Tensor encode(const torch::Tensor& frames) {
    // Channels-last throughout: the LayerNorms reduce over channels, which is then the contiguous dimension.
    const auto blocks = torch::pixel_unshuffle(frames, 2).contiguous(torch::MemoryFormat::ChannelsLast);
    auto x = timed(0, [&] { return norm(0, enc1(blocks), true); });
    x = timed(1, [&] { return norm(1, enc2(x), true); });
    return timed(2, [&] { return norm(2, enc3(x), true); });
  }

  /// Everything that depends on a frame alone: the encoder and lstm1's input share of its gates,
  /// frames [T, 1, S, S] -> [T, 4 l, S/8, S/8].
  torch::Tensor first_gates(const torch::Tensor& frames) {
    const auto x = encode(frames);
    return timed(3, [&] { return lstm1->input_share(x); });
  }

  /// The rest from first_gates' output, layer by layer: no layer feeds back into the one below it, so each
  /// ConvLSTM runs its whole sequence before the next starts, its input convolution batched over the T steps
  /// (ConvLstmCellImpl::sequence).
  torch::Tensor from_gates(const torch::Tensor& gates) {
    const auto n1 = norm(3, timed(3, [&] { return lstm1->recurrence(gates); }));
    const auto n2 = norm(4, timed(4, [&] { return lstm2->sequence(n1); }));
    return decode(norm(5, timed(5, [&] { return lstm3->sequence(n2); })));
  }

  /// The decoder: the last ConvLSTM's states [T, l, S/8, S/8] -> frames [T, 1, S, S].
  torch::Tensor decode(torch::Tensor y) {
    y = timed(6, [&] { return upsample(6, dec1, y); });
    y = timed(7, [&] { return upsample(7, dec2, y); });
    return timed(8, [&] { return torch::sigmoid(torch::pixel_shuffle(out(y), 2)); });
  }

  /// Step by step through the three cells, one [input, hidden] convolution per cell and step: the cell as
  /// written, the reference path's, kept to check the layer-wise recurrence against and to time it beside.
  torch::Tensor stepwise_recurrence(const torch::Tensor& x) {
    const auto T = x.size(0), H = x.size(2), W = x.size(3);
    auto zeros = [&](int channels) { return torch::zeros({1, channels, H, W}); };
    auto h1 = zeros(config.lstm_channels), c1 = h1.clone(), h2 = zeros(config.bottleneck_channels), c2 = h2.clone(), h3 = zeros(config.lstm_channels),
         c3 = h3.clone();
    std::vector<torch::Tensor> outputs;
    for (std::int64_t t = 0; t < T; ++t) {
      const auto xt = x.narrow(0, t, 1);
      timed(3, [&] {
        std::tie(h1, c1) = lstm1(xt, h1, c1);
        return h1;
      });
      const auto n1 = norm(3, h1);
      timed(4, [&] {
        std::tie(h2, c2) = lstm2(n1, h2, c2);
        return h2;
      });
      const auto n2 = norm(4, h2);
      timed(5, [&] {
        std::tie(h3, c3) = lstm3(n2, h3, c3);
        return h3;
      });
      outputs.push_back(norm(5, h3));
    }
    return torch::cat(outputs, 0);
  }

  ConvLstmConfig config;
  bool reference = false;  ///< plain torch ops throughout (ConvLstmAutoencoder::set_reference_path)
  nn::Conv2d enc1{nullptr}, enc2{nullptr}, enc3{nullptr}, out{nullptr};
  ConvLstmCell lstm1{nullptr}, lstm2{nullptr}, lstm3{nullptr};
  nn::Conv2d dec1{nullptr}, dec2{nullptr};
  std::vector<ChannelNorm> norms;
  std::vector<Layer> layers;
  std::vector<double> seconds;
  bool profiling = false;
};
TORCH_MODULE(Network);

}  // namespace

/// torch::optim::Adam::step on the same optimizer's state, with the model's options (no weight decay, no
/// AMSGrad), one hand-written pass per parameter (kernels::adam_step) instead of six torch ops: the
/// reference path takes the optimizer's own step, and either may follow the other.
void fused_adam_step(torch::optim::Adam& adam) {
  torch::NoGradGuard no_grad;
  for (auto& group : adam.param_groups()) {
    const auto& options = static_cast<const torch::optim::AdamOptions&>(group.options());
    require(options.weight_decay() == 0 && !options.amsgrad(), "optimizer", "the fused Adam step has no weight decay nor AMSGrad");
    const auto [beta1, beta2] = options.betas();
    for (torch::Tensor& p : group.params()) {
      if (!p.grad().defined()) continue;
      auto& slot = adam.state()[c10::guts::to_string(p.unsafeGetTensorImpl())];
      if (!slot) {  // as torch's step starts a parameter's state
        auto fresh = std::make_unique<torch::optim::AdamParamState>();
        fresh->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        fresh->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        slot = std::move(fresh);
      }
      auto& state = static_cast<torch::optim::AdamParamState&>(*slot);
      state.step(state.step() + 1);
      const double bias_correction1 = 1 - std::pow(beta1, double(state.step())), bias_correction2 = 1 - std::pow(beta2, double(state.step()));
      // The buffers are walked element by element: all in the parameter's own (contiguous) layout.
      const torch::Tensor grad = p.grad().contiguous();
      require(p.is_contiguous() && state.exp_avg().is_contiguous() && state.exp_avg_sq().is_contiguous(), "optimizer",
              "a parameter is not contiguous");
      kernels::adam_step(p.data_ptr<float>(), grad.data_ptr<float>(), state.exp_avg().data_ptr<float>(), state.exp_avg_sq().data_ptr<float>(),
                         p.numel(), float(beta1), float(beta2), float(options.lr() / bias_correction1), float(std::sqrt(bias_correction2)),
                         float(options.eps()));
    }
  }
}

struct ConvLstmAutoencoder::Impl : detail::ModelState<ConvLstmConfig, Network> {
  explicit Impl(const ConvLstmConfig& c, std::uint64_t s) : ModelState(c, s, torch::optim::AdamOptions(c.learning_rate)) {}

  /// A frame of the last clip reconstructed and its first_gates() row. A trial scores overlapping clips
  /// (the newest frames every score_every_ticks ticks), so most of a clip's frames were in the last one and
  /// are not encoded again. Cleared whenever the weights change.
  struct EncodedFrame {
    std::vector<float> pixels;
    torch::Tensor gates;  ///< [1, 4 l, S/8, S/8]
  };
  std::vector<EncodedFrame> encoded;

  /// first_gates() of the clip's frames (x: the clip as a tensor); a frame the last clip also had is taken
  /// from `encoded` instead of encoded again.
  torch::Tensor first_gates(const Clip& clip, const torch::Tensor& x) {
    std::vector<torch::Tensor> rows(clip.size());
    std::vector<std::int64_t> fresh;
    for (std::size_t i = 0; i < clip.size(); ++i) {
      const std::vector<float>& pixels = clip[i].pixels;
      for (const EncodedFrame& e : encoded)
        if (e.pixels.size() == pixels.size() && std::memcmp(e.pixels.data(), pixels.data(), pixels.size() * sizeof(float)) == 0) {
          rows[i] = e.gates;
          break;
        }
      if (!rows[i].defined()) fresh.push_back(std::int64_t(i));
    }
    if (!fresh.empty()) {
      const torch::Tensor computed = network->first_gates(x.index_select(0, torch::tensor(fresh)));
      for (std::size_t k = 0; k < fresh.size(); ++k) rows[std::size_t(fresh[k])] = computed.narrow(0, std::int64_t(k), 1);
    }
    encoded.clear();
    for (std::size_t i = 0; i < clip.size(); ++i) encoded.push_back({clip[i].pixels, rows[i]});
    return torch::cat(rows, 0);
  }

  torch::Tensor input(const Clip& clip) const { return detail::clip_to_tensor(clip, config.frames, config.size); }
};

ConvLstmAutoencoder::ConvLstmAutoencoder(ConvLstmConfig config, std::uint64_t seed)
    : TorchModelOf(kArchitecture, config, seed), impl_(std::make_unique<Impl>(this->config(), seed)) {}
ConvLstmAutoencoder::~ConvLstmAutoencoder() = default;

Clip ConvLstmAutoencoder::reconstruct(const Clip& clip) {
  const torch::Tensor x = impl_->input(clip);
  torch::NoGradGuard no_grad;
  Network& network = impl_->network;
  if (network->reference) return detail::tensor_to_frames(network->forward(x));
  return detail::tensor_to_frames(network->from_gates(impl_->first_gates(clip, x)));
}

double ConvLstmAutoencoder::train_step(const Clip& clip) { return train_step(std::vector<Clip>{clip}); }

double ConvLstmAutoencoder::train_step(const std::vector<Clip>& clips) {
  require(!clips.empty(), "clips", "a training step needs at least one clip");
  std::vector<torch::Tensor> inputs;
  for (const Clip& clip : clips) inputs.push_back(impl_->input(clip));  // all refused before any gradient
  impl_->encoded.clear();                                               // the weights are about to change
  impl_->optimizer.zero_grad();
  double total = 0.0;
  for (const torch::Tensor& x : inputs) {
    // The network runs a clip as one sequence, so a batch is gradients accumulated over its clips.
    const torch::Tensor loss = torch::mse_loss(impl_->network->forward(x), x) / double(inputs.size());
    loss.backward();
    total += loss.item<double>();
  }
  if (impl_->network->reference)
    impl_->optimizer.step();
  else
    fused_adam_step(impl_->optimizer);
  return total;
}

std::vector<std::vector<float>> ConvLstmAutoencoder::loss_gradients(const Clip& clip) {
  const torch::Tensor x = impl_->input(clip);
  impl_->optimizer.zero_grad();
  torch::mse_loss(impl_->network->forward(x), x).backward();
  std::vector<std::vector<float>> gradients;
  for (const torch::Tensor& p : impl_->network->parameters()) {
    const torch::Tensor g = p.grad().contiguous();
    gradients.emplace_back(g.data_ptr<float>(), g.data_ptr<float>() + g.numel());
  }
  impl_->optimizer.zero_grad();
  return gradients;
}

ClipScore ConvLstmAutoencoder::score(const Clip& clip, const SsimConfig& ssim) { return score_reconstruction(clip, reconstruct(clip), ssim); }
torch::nn::Module& ConvLstmAutoencoder::module() const { return *impl_->network; }
void ConvLstmAutoencoder::weights_changed() { impl_->encoded.clear(); }

double ConvLstmAutoencoder::forward_gflop() const {
  double mac = 0;
  for (const Layer& l : impl_->network->layers) mac += l.mac_per_frame;
  return 2.0 * mac * impl_->config.frames / 1e9;
}

void ConvLstmAutoencoder::set_reference_path(bool on) {
  impl_->encoded.clear();  // computed the other way
  impl_->network->reference = on;
}

void ConvLstmAutoencoder::set_profiling(bool on) {
  impl_->network->profiling = on;
  std::fill(impl_->network->seconds.begin(), impl_->network->seconds.end(), 0.0);
}

std::vector<LayerTime> ConvLstmAutoencoder::layer_times() const {
  std::vector<LayerTime> times;
  const auto& net = *impl_->network;
  for (std::size_t i = 0; i < net.layers.size(); ++i)
    times.push_back({net.layers[i].name, net.seconds[i], 2.0 * net.layers[i].mac_per_frame * impl_->config.frames / 1e9});
  return times;
}

}  // namespace vemx::memory
