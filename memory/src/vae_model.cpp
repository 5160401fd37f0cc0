#include <stdexcept>

#include "torch_common.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"

namespace vemx::memory {

namespace {

namespace nn = torch::nn;

/// Four stride-2 convolutions to size/16, a 200-d Gaussian latent, and the mirror image back.
struct VaeNetworkImpl : nn::Module {
  explicit VaeNetworkImpl(const VaeConfig& c) : config(c), cells(c.size / 16) {
    const int flat = 256 * cells * cells;
    enc1 = register_module("enc1", nn::Conv2d(nn::Conv2dOptions(1, 32, 4).stride(2).padding(1)));
    enc2 = register_module("enc2", nn::Conv2d(nn::Conv2dOptions(32, 64, 4).stride(2).padding(1)));
    enc3 = register_module("enc3", nn::Conv2d(nn::Conv2dOptions(64, 128, 4).stride(2).padding(1)));
    enc4 = register_module("enc4", nn::Conv2d(nn::Conv2dOptions(128, 256, 4).stride(2).padding(1)));
    mu = register_module("mu", nn::Linear(flat, c.latent));
    logvar = register_module("logvar", nn::Linear(flat, c.latent));
    expand = register_module("expand", nn::Linear(c.latent, flat));
    dec1 = register_module("dec1", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(256, 128, 4).stride(2).padding(1)));
    dec2 = register_module("dec2", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(128, 64, 4).stride(2).padding(1)));
    dec3 = register_module("dec3", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(64, 32, 4).stride(2).padding(1)));
    dec4 = register_module("dec4", nn::ConvTranspose2d(nn::ConvTranspose2dOptions(32, 1, 4).stride(2).padding(1)));
  }
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& x) {
    auto h = torch::relu(enc4(torch::relu(enc3(torch::relu(enc2(torch::relu(enc1(x))))))));
    h = h.flatten(1);
    return {mu(h), logvar(h)};
  }
  torch::Tensor decode(const torch::Tensor& z) {
    auto h = torch::relu(expand(z)).view({z.size(0), 256, cells, cells});
    return torch::sigmoid(dec4(torch::relu(dec3(torch::relu(dec2(torch::relu(dec1(h))))))));
  }
  double mac() const {
    const double s = config.size, flat = 256.0 * cells * cells;
    auto px = [&](double d) { return (s / d) * (s / d); };
    const double conv = px(2) * 32 * 16 + px(4) * 64 * 32 * 16 + px(8) * 128 * 64 * 16 + px(16) * 256 * 128 * 16;
    return 2 * conv + 3 * flat * config.latent;  // encoder, its mirror, and the three linear layers
  }
  VaeConfig config;
  int cells;
  nn::Conv2d enc1{nullptr}, enc2{nullptr}, enc3{nullptr}, enc4{nullptr};
  nn::Linear mu{nullptr}, logvar{nullptr}, expand{nullptr};
  nn::ConvTranspose2d dec1{nullptr}, dec2{nullptr}, dec3{nullptr}, dec4{nullptr};
};
TORCH_MODULE(VaeNetwork);

}  // namespace

struct VaeBaseline::Impl : detail::ModelState<VaeConfig, VaeNetwork> {
  Impl(const VaeConfig& c, std::uint64_t s) : ModelState(c, s, torch::optim::AdamOptions(c.learning_rate)) {}
};

VaeBaseline::VaeBaseline(VaeConfig config, std::uint64_t seed)
    : TorchModelOf(kArchitecture, config, seed), impl_(std::make_unique<Impl>(this->config(), seed)) {}
VaeBaseline::~VaeBaseline() = default;

GreyImage VaeBaseline::reconstruct(const GreyImage& frame) {
  const torch::Tensor x = detail::frames_to_tensor({frame}, impl_->config.size, "frame");
  torch::NoGradGuard no_grad;
  return detail::tensor_to_frames(impl_->network->decode(impl_->network->encode(x).first)).front();
}

double VaeBaseline::train_step(const GreyImage& frame) { return train_step(std::vector<GreyImage>(1, frame)); }

double VaeBaseline::train_step(const std::vector<GreyImage>& frames) {
  require(!frames.empty(), "frames", "a training step needs at least one frame");
  const torch::Tensor x = detail::frames_to_tensor(frames, impl_->config.size, "frame");
  impl_->optimizer.zero_grad();
  const auto [mu, logvar] = impl_->network->encode(x);
  const auto z = mu + torch::randn_like(mu) * torch::exp(0.5 * logvar);
  const auto mse = torch::mse_loss(impl_->network->decode(z), x);
  const auto kl = -0.5 * torch::sum(1 + logvar - mu.pow(2) - logvar.exp(), 1).mean();
  const torch::Tensor loss = impl_->config.mse_weight * mse + kl;
  loss.backward();
  impl_->optimizer.step();
  return loss.item<double>();
}

double VaeBaseline::forward_gflop() const { return 2.0 * impl_->network->mac() / 1e9; }
torch::nn::Module& VaeBaseline::module() const { return *impl_->network; }

namespace {
void check_one_frame(const Clip& clip) {
  if (clip.size() != 1) throw InvalidArgument("clip", std::to_string(clip.size()) + " frames, the model takes 1");
}
}  // namespace

ClipScore VaeBaseline::score(const Clip& clip, const SsimConfig& ssim) {
  check_one_frame(clip);
  return score_reconstruction(clip, {reconstruct(clip.front())}, ssim);
}

double VaeBaseline::learn(const std::vector<Clip>& clips) {
  require(!clips.empty(), "clips", "a training step needs at least one clip");
  std::vector<GreyImage> frames;
  for (const Clip& clip : clips) {
    check_one_frame(clip);
    frames.push_back(clip.front());
  }
  return train_step(frames);
}

}  // namespace vemx::memory
