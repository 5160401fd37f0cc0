#pragma once
// Shared LibTorch plumbing for the models (only memory/src includes torch).

#include <torch/torch.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"

namespace vemx::memory {

template <typename C>
TorchModelOf<C>::TorchModelOf(std::string_view architecture, const C& config, std::uint64_t seed)
    : TorchModel(architecture, (validate(config), clip_shape_of(config)), hyperparameters_json(config), seed), config_(config) {}

}  // namespace vemx::memory

namespace vemx::memory::detail {

/// Frames as a [N, 1, size, size] float tensor; refuses frames of another size.
torch::Tensor frames_to_tensor(const std::vector<GreyImage>& frames, int size, const char* what);
/// A clip of `frames` frames as a [frames, 1, size, size] tensor; vemx::InvalidArgument("clip", ...) for a clip
/// of another length or frame size.
torch::Tensor clip_to_tensor(const Clip& clip, int frames, int size);
std::vector<GreyImage> tensor_to_frames(const torch::Tensor& batch);

std::vector<char> save_state(const torch::nn::Module& module);
/// The module's named parameters, then its named buffers: the tensors save_state() writes, in its order.
std::vector<TensorShape> state_shapes(const torch::nn::Module& module);
/// Checks every tensor of the archive against the module (names and shapes) before changing anything;
/// refusals are vemx::IncompatibleModel("MODEL weights", reason).
void load_state(torch::nn::Module& module, const std::vector<char>& archive, std::string_view model_name);
void copy_state(torch::nn::Module& to, const torch::nn::Module& from);
std::size_t count_parameters(const torch::nn::Module& module);

/// What each model's Impl starts with: its model's configuration (validated, and outliving it), the network
/// (its initial weights from `seed`) and its Adam optimizer.
template <typename Config, typename Network>
struct ModelState {
  ModelState(const Config& c, std::uint64_t seed, const torch::optim::AdamOptions& adam)
      : config(c), network((torch::manual_seed(seed), Network(c))), optimizer(network->parameters(), adam) {}
  const Config& config;
  Network network;
  torch::optim::Adam optimizer;
};

/// Layer normalisation over channels at each position (Keras' LayerNormalization(axis=-1) on NHWC).
struct ChannelNormImpl : torch::nn::Module {
  explicit ChannelNormImpl(int channels);
  torch::Tensor forward(const torch::Tensor& x);
  /// The same function as forward(), followed by a ReLU where `relu`, in one hand-written pass with its own
  /// backward (kernels.hpp): torch's layer_norm is slow over rows as short as a pixel's channels. The
  /// result is channels-last. `upscale` r > 1 folds a pixel shuffle in: x [N, r * r * C, H, W] then has its
  /// channels in (dy, dx, channel) order (not pixel_shuffle's (channel, dy, dx)), and the result is
  /// [N, C, H * r, W * r], as pixel_shuffle would lay it out.
  torch::Tensor fused(const torch::Tensor& x, bool relu, int upscale = 1);
  torch::Tensor weight, bias;
};
TORCH_MODULE(ChannelNorm);

}  // namespace vemx::memory::detail
