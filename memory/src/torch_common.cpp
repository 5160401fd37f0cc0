#include "torch_common.hpp"

#include "kernels.hpp"

#include <malloc.h>

#include <mutex>
#include <stdexcept>

#include "vemx/common/errors.hpp"

namespace vemx::memory {

void configure_torch_runtime() {
  static std::once_flag once;
  std::call_once(once, [] {
    // glibc returns large freed blocks to the kernel by default; LibTorch then pays page faults on every
    // step. Keeping them mapped is 1.3-2x faster (DESIGN.md).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    torch::set_num_threads(1);
  });
}

TorchModel::TorchModel(std::string_view architecture, ClipShape clip, nlohmann::json hyperparameters, std::uint64_t seed)
    : architecture_(architecture), clip_(clip), hyperparameters_(std::move(hyperparameters)), seed_(seed) {
  configure_torch_runtime();
}

std::vector<TensorShape> TorchModel::tensors() const { return detail::state_shapes(module()); }
std::vector<char> TorchModel::save_weights() const { return detail::save_state(module()); }
std::size_t TorchModel::parameter_count() const { return detail::count_parameters(module()); }

void TorchModel::load_weights(const std::vector<char>& archive) {
  detail::load_state(module(), archive, architecture_);
  weights_changed();
}

void TorchModel::copy_weights_from(const NoveltyModel& from) {
  const auto* other = dynamic_cast<const TorchModel*>(&from);
  const bool same = other != nullptr && other->architecture_ == architecture_ && other->clip_shape() == clip_shape() && other->tensors() == tensors();
  if (!same) throw IncompatibleModel("copy_weights_from", "the two models have different architectures");
  detail::copy_state(module(), other->module());
  weights_changed();
}

std::unique_ptr<NoveltyModel> TorchModel::clone() const {
  auto copy = novelty_models().create(architecture_, hyperparameters_, seed_);
  copy->copy_weights_from(*this);
  return copy;
}

namespace detail {

torch::Tensor frames_to_tensor(const std::vector<GreyImage>& frames, int size, const char* what) {
  auto t = torch::empty({std::int64_t(frames.size()), 1, size, size}, torch::kFloat32);
  float* out = t.data_ptr<float>();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const GreyImage& f = frames[i];
    if (f.width != size || f.height != size || f.pixels.size() != std::size_t(size) * std::size_t(size))
      throw InvalidArgument(what, "frame " + std::to_string(i) + " is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                                      ", the model takes " + std::to_string(size) + "x" + std::to_string(size));
    std::copy(f.pixels.begin(), f.pixels.end(), out + i * std::size_t(size) * std::size_t(size));
  }
  return t;
}

torch::Tensor clip_to_tensor(const Clip& clip, int frames, int size) {
  if (int(clip.size()) != frames) throw InvalidArgument("clip", std::to_string(clip.size()) + " frames, the model takes " + std::to_string(frames));
  return frames_to_tensor(clip, size, "clip");
}

std::vector<GreyImage> tensor_to_frames(const torch::Tensor& batch) {
  const torch::Tensor t = batch.detach().contiguous().to(torch::kFloat32);
  const int n = int(t.size(0)), h = int(t.size(2)), w = int(t.size(3));
  std::vector<GreyImage> frames(static_cast<std::size_t>(n));
  const float* p = t.data_ptr<float>();
  for (int i = 0; i < n; ++i) {
    frames[std::size_t(i)] = {w, h, std::vector<float>(p + std::size_t(i) * std::size_t(w * h), p + std::size_t(i + 1) * std::size_t(w * h))};
  }
  return frames;
}

std::vector<char> save_state(const torch::nn::Module& module) {
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& item : module.named_parameters()) dict.insert(item.key(), item.value().detach().clone());
  for (const auto& item : module.named_buffers()) dict.insert(item.key(), item.value().detach().clone());
  return torch::pickle_save(c10::IValue(dict));
}

namespace {

/// The archive's dict of tensors; refuses an archive torch cannot read or one that holds no dict.
c10::impl::GenericDict read_archive(const std::vector<char>& archive, const std::string& field) {
  c10::IValue value;
  try {
    value = torch::pickle_load(archive);
  } catch (const std::exception& e) {
    throw IncompatibleModel(field, "not a readable archive (" + std::string(e.what()).substr(0, 120) + ")");
  }
  if (!value.isGenericDict()) throw IncompatibleModel(field, "the archive holds no dict of tensors");
  return value.toGenericDict();
}

/// Every expected tensor present with its shape, and no other.
void check_dict(const c10::impl::GenericDict& dict, const std::vector<TensorShape>& expected, const std::string& field) {
  for (const TensorShape& target : expected) {
    const auto it = dict.find(target.name);
    if (it == dict.end()) throw IncompatibleModel(field, "tensor '" + target.name + "' is missing");
    if (!it->value().isTensor()) throw IncompatibleModel(field, "'" + target.name + "' is not a tensor");
    const torch::Tensor t = it->value().toTensor();
    if (t.sizes() != c10::IntArrayRef(target.shape))
      throw IncompatibleModel(
          field, "tensor '" + target.name + "' has shape " + c10::str(t.sizes()) + ", the model needs " + c10::str(c10::IntArrayRef(target.shape)));
  }
  if (dict.size() != expected.size())
    throw IncompatibleModel(field, "the archive holds " + std::to_string(dict.size()) + " tensors, the model has " + std::to_string(expected.size()));
}

std::string weights_field(std::string_view model_name) { return std::string(model_name) + " weights"; }

}  // namespace

std::vector<TensorShape> state_shapes(const torch::nn::Module& module) {
  std::vector<TensorShape> shapes;
  for (const auto& item : module.named_parameters()) shapes.push_back({item.key(), item.value().sizes().vec()});
  for (const auto& item : module.named_buffers()) shapes.push_back({item.key(), item.value().sizes().vec()});
  return shapes;
}

void load_state(torch::nn::Module& module, const std::vector<char>& archive, std::string_view model_name) {
  const std::string field = weights_field(model_name);
  const auto dict = read_archive(archive, field);
  check_dict(dict, state_shapes(module), field);
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_parameters()) item.value().copy_(dict.at(item.key()).toTensor());
  for (auto& item : module.named_buffers()) item.value().copy_(dict.at(item.key()).toTensor());
}

void copy_state(torch::nn::Module& to, const torch::nn::Module& from) {
  torch::NoGradGuard no_grad;
  auto target = to.named_parameters();
  for (const auto& item : from.named_parameters()) target[item.key()].copy_(item.value());
  auto target_buffers = to.named_buffers();
  for (const auto& item : from.named_buffers()) target_buffers[item.key()].copy_(item.value());
}

std::size_t count_parameters(const torch::nn::Module& module) {
  std::size_t n = 0;
  for (const auto& p : module.parameters()) n += std::size_t(p.numel());
  return n;
}

ChannelNormImpl::ChannelNormImpl(int channels) {
  weight = register_parameter("weight", torch::ones({1, channels, 1, 1}));
  bias = register_parameter("bias", torch::zeros({1, channels, 1, 1}));
}

namespace {

constexpr double kChannelNormEpsilon = 1e-3;  // Keras'

/// ChannelNormImpl::fused as an autograd function over channels-last buffers.
struct ChannelNormFunction : torch::autograd::Function<ChannelNormFunction> {
  static kernels::RowLayout layout_of(const torch::Tensor& x, int upscale) { return {x.size(0), int(x.size(2)), int(x.size(3)), upscale}; }

  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& input, const torch::Tensor& weight,
                               const torch::Tensor& bias, bool relu, std::int64_t upscale) {
    const auto x = input.contiguous(torch::MemoryFormat::ChannelsLast);
    const auto layout = layout_of(x, int(upscale));
    const auto channels = x.size(1) / (upscale * upscale);
    const auto out = torch::empty({x.size(0), channels, x.size(2) * upscale, x.size(3) * upscale},
                                  torch::TensorOptions().memory_format(torch::MemoryFormat::ChannelsLast));
    const auto mean = torch::empty({layout.rows()}), rstd = torch::empty({layout.rows()});
    kernels::channel_norm(x.data_ptr<float>(), weight.contiguous().data_ptr<float>(), bias.contiguous().data_ptr<float>(), float(kChannelNormEpsilon),
                          relu, out.data_ptr<float>(), mean.data_ptr<float>(), rstd.data_ptr<float>(), layout, int(channels));
    ctx->save_for_backward({x, weight, mean, rstd, out});
    ctx->saved_data["relu"] = relu;
    ctx->saved_data["upscale"] = upscale;
    return out;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx, torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &weight = saved[1], &mean = saved[2], &rstd = saved[3], &out = saved[4];
    const auto out_grad = grads[0].contiguous(torch::MemoryFormat::ChannelsLast);
    const auto x_grad = torch::empty_like(x, torch::MemoryFormat::ChannelsLast);
    const auto weight_grad = torch::zeros_like(weight), bias_grad = torch::zeros_like(weight);
    kernels::channel_norm_backward(x.data_ptr<float>(), weight.contiguous().data_ptr<float>(), mean.data_ptr<float>(), rstd.data_ptr<float>(),
                                   ctx->saved_data["relu"].toBool(), out.data_ptr<float>(), out_grad.data_ptr<float>(), x_grad.data_ptr<float>(),
                                   weight_grad.data_ptr<float>(), bias_grad.data_ptr<float>(), layout_of(x, int(ctx->saved_data["upscale"].toInt())),
                                   int(out.size(1)));
    return {x_grad, weight_grad, bias_grad, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor ChannelNormImpl::fused(const torch::Tensor& x, bool relu, int upscale) {
  return ChannelNormFunction::apply(x, weight, bias, relu, std::int64_t(upscale));
}

torch::Tensor ChannelNormImpl::forward(const torch::Tensor& x) {
  // One fused layer_norm over the channels of an NHWC view (contiguous when x is channels-last, as the
  // network keeps it), instead of separate reductions across the strided channel dimension.
  const auto channels = x.size(1);
  const auto y = torch::layer_norm(x.permute({0, 2, 3, 1}), {channels}, weight.view({channels}), bias.view({channels}), kChannelNormEpsilon);
  return y.permute({0, 3, 1, 2});
}

}  // namespace detail

void check_weights(const std::vector<char>& archive, const std::vector<TensorShape>& expected, std::string_view architecture) {
  const std::string field = detail::weights_field(architecture);
  detail::check_dict(detail::read_archive(archive, field), expected, field);
}

}  // namespace vemx::memory
