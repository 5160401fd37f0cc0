#pragma once
// The episodic memory's networks, each a NoveltyModel (novelty_model.hpp) behind a torch-free interface
// (LibTorch stays in memory/src):
//  - ConvLstmAutoencoder ("convlstm"): reconstructs a clip of T grey frames through a convolutional encoder,
//    a stack of ConvLSTMs with a bottleneck, and a transposed-convolution decoder; MSE loss, Adam 1e-4 (the
//    paper).
//  - CodeConvLstmAutoencoder ("convlstm_code"): the network of the paper's published code (lstmAE.py) layer
//    for layer: 11x11 stride-4 and 5x5 stride-2 convolutions, ConvLSTMs of 64, 32 and 64 channels, the
//    transposed convolutions back and an 11x11 sigmoid output, LayerNorm after every layer and no ReLU; Adam
//    1.5e-4 with the code's epsilon and decay.
//  - VaeBaseline ("vae"): the paper code's CVAE baseline, one frame through a convolutional VAE with a 200-d
//    latent; loss 1000 * MSE + KL, Adam 5e-4.
// Both run on one CPU thread (DESIGN.md: LibTorch is fastest that way beside a busy core). The registry
// (novelty_models()) lists them; code that does not need one architecture's own methods takes a NoveltyModel.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/ssim.hpp"

namespace torch::nn {
class Module;
}  // namespace torch::nn

namespace vemx::memory {

struct ConvLstmConfig {
  int frames = 10;               ///< T, the paper's clip length
  int size = 64;                 ///< square input in pixels: 64 (default), 128 or 256
  bool layer_norm = true;        ///< LayerNorm after each layer, as the paper's code has it
  int encoder_channels = 64;     ///< the spatial encoder's output, at size / 8
  int lstm_channels = 48;        ///< outer ConvLSTMs
  int bottleneck_channels = 24;  ///< the middle ConvLSTM
  double learning_rate = 1e-4;   ///< Adam, the paper

  /// The hyperparameters: a checkpoint manifest's "hyperparameters" object (memory/checkpoint.hpp) holds
  /// these under these names. Cross-field rule in validate(): size a multiple of 8.
  static constexpr auto fields() {
    using S = ConvLstmConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("frames", &S::frames, "", closed(1, 1000), "frames per clip"),
        number("size", &S::size, "px", closed(16, 1024), "square input"),
        flag("layer_norm", &S::layer_norm, "LayerNorm after each layer"),
        number("encoder_channels", &S::encoder_channels, "", at_least(1), "the spatial encoder's output channels"),
        number("lstm_channels", &S::lstm_channels, "", at_least(1), "the outer ConvLSTMs' channels"),
        number("bottleneck_channels", &S::bottleneck_channels, "", at_least(1), "the middle ConvLSTM's channels"),
        number("learning_rate", &S::learning_rate, "", positive().finite_only(), "Adam's learning rate"),
    };
  }
};

struct CodeConvLstmConfig {
  int frames = 10;                    ///< T, the code's window
  int size = 64;                      ///< square input in pixels; the code's 256
  double learning_rate = 1.5e-4;      ///< Adam, lstmAE.py
  double adam_epsilon = 1e-6;         ///< lstmAE.py
  double learning_rate_decay = 1e-5;  ///< Keras' decay: step t trains at learning_rate / (1 + decay * t)

  /// The hyperparameters, as ConvLstmConfig's. Cross-field rule in validate(): size a multiple of 8.
  static constexpr auto fields() {
    using S = CodeConvLstmConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("frames", &S::frames, "", closed(1, 1000), "frames per clip"),
        number("size", &S::size, "px", closed(16, 1024), "square input"),
        number("learning_rate", &S::learning_rate, "", positive().finite_only(), "Adam's learning rate"),
        number("adam_epsilon", &S::adam_epsilon, "", positive().finite_only(), "Adam's epsilon"),
        number("learning_rate_decay", &S::learning_rate_decay, "", at_least(0).finite_only(),
               "step t trains at learning_rate / (1 + decay * t), as Keras' decay"),
    };
  }
};

struct VaeConfig {
  int size = 64;
  int latent = 200;             ///< the paper code's latent size
  double mse_weight = 1000.0;   ///< loss = mse_weight * MSE + KL
  double learning_rate = 5e-4;  ///< Adam, the paper's code

  /// The hyperparameters, as ConvLstmConfig's. Cross-field rule in validate(): size a multiple of 16.
  static constexpr auto fields() {
    using S = VaeConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("size", &S::size, "px", closed(16, 1024), "square input"),
        number("latent", &S::latent, "", at_least(1), "latent size"),
        number("mse_weight", &S::mse_weight, "", positive().finite_only(), "loss = mse_weight * MSE + KL"),
        number("learning_rate", &S::learning_rate, "", positive().finite_only(), "Adam's learning rate"),
    };
  }
};

/// Checks every hyperparameter's range (the configs' fields()) and the size rule; throws
/// vemx::InvalidArgument naming the field ("size: must be a multiple of 8"). The models' constructors call it.
void validate(const ConvLstmConfig& config);
void validate(const VaeConfig& config);
void validate(const CodeConvLstmConfig& config);

/// The clip a model of the configuration takes: T frames of size x size; the VAE's newest frame alone.
inline ClipShape clip_shape_of(const ConvLstmConfig& c) { return {c.frames, c.size, c.size}; }
inline ClipShape clip_shape_of(const CodeConvLstmConfig& c) { return {c.frames, c.size, c.size}; }
inline ClipShape clip_shape_of(const VaeConfig& c) { return {1, c.size, c.size}; }

/// Time spent per layer by the last forward passes, for the benchmark's split.
struct LayerTime {
  std::string layer;
  double seconds = 0.0;
  double gflop = 0.0;  ///< per call, multiply-adds counted as two
};

/// What the LibTorch models share: their architecture, clip and hyperparameters, fixed at construction, and
/// their weights as one torch module, saved, loaded, listed, counted, copied and cloned alike.
/// copy_weights_from() takes a model of the same architecture, clip and tensors (so of the same
/// configuration but for the optimizer's settings), leaving this model's optimizer state alone; clone() is
/// the registry's model of the same hyperparameters and seed with these weights.
class TorchModel : public NoveltyModel {
 public:
  std::string_view architecture() const final { return architecture_; }
  int frames_per_clip() const final { return clip_.frames; }
  int frame_width() const final { return clip_.width; }
  int frame_height() const final { return clip_.height; }
  nlohmann::json hyperparameters() const final { return hyperparameters_; }
  std::vector<TensorShape> tensors() const final;
  std::vector<char> save_weights() const final;
  void load_weights(const std::vector<char>& archive) final;
  std::unique_ptr<NoveltyModel> clone() const final;
  void copy_weights_from(const NoveltyModel& other) final;
  std::size_t parameter_count() const;

 protected:
  TorchModel(std::string_view architecture, ClipShape clip, nlohmann::json hyperparameters, std::uint64_t seed);
  /// The network whose parameters and buffers are the weights (torch modules are handles: const here
  /// still lets the caller change the weights).
  virtual torch::nn::Module& module() const = 0;
  /// After the weights were loaded or copied: what a model caches of its old weights goes.
  virtual void weights_changed() {}

 private:
  std::string_view architecture_;
  ClipShape clip_;
  nlohmann::json hyperparameters_;
  std::uint64_t seed_;
};

/// A TorchModel of configuration C: the configuration it was made with (validated before its network is
/// built), its clip and hyperparameters derived from it.
template <typename C>
class TorchModelOf : public TorchModel {
 public:
  using Config = C;
  const Config& config() const { return config_; }

 protected:
  TorchModelOf(std::string_view architecture, const C& config, std::uint64_t seed);

 private:
  C config_;
};

class ConvLstmAutoencoder final : public TorchModelOf<ConvLstmConfig> {
 public:
  static constexpr std::string_view kArchitecture = "convlstm";

  explicit ConvLstmAutoencoder(ConvLstmConfig config = {}, std::uint64_t seed = 0);
  ~ConvLstmAutoencoder() override;

  /// The reconstruction of all T frames, in clip order. Throws vemx::InvalidArgument on a wrong clip.
  Clip reconstruct(const Clip& clip);
  /// One Adam step on the clip; returns the MSE before the step.
  double train_step(const Clip& clip);
  /// One Adam step on the mean MSE of several clips (their gradients summed before the step, as a batch
  /// would); returns that mean before the step. Throws vemx::InvalidArgument when `clips` is empty.
  double train_step(const std::vector<Clip>& clips);
  /// The gradient of the clip's MSE on every tensor of tensors(), in that order and flattened, without a
  /// step: to check the default path's hand-written backward passes against the reference path's.
  std::vector<std::vector<float>> loss_gradients(const Clip& clip);
  /// Multiply-adds of one clip's forward pass, as FLOPs (x2).
  double forward_gflop() const;

  /// Per-layer timing of forward passes (off by default: it synchronises every layer).
  void set_profiling(bool on);
  /// The model as written, in torch's own ops: the recurrence cell by cell and step by step, one
  /// convolution over [input, hidden] each, torch's layer norm and pixel shuffle, torch's Adam step. The
  /// default (faster) runs each cell's input convolution batched over the clip, the recurrence, the norms
  /// (with the decoder's pixel shuffles) and the Adam step in hand-written kernels. The same function of
  /// the same weights and optimizer state; kept to check the default against and to time beside it.
  void set_reference_path(bool on);
  std::vector<LayerTime> layer_times() const;

  // NoveltyModel: a clip of config().frames frames of size x size; score() is the SSIM of every frame
  // against reconstruct(); learn() is train_step(clips).
  ClipScore score(const Clip& clip, const SsimConfig& ssim = {}) override;
  double learn(const std::vector<Clip>& clips) override { return train_step(clips); }

 private:
  torch::nn::Module& module() const override;
  void weights_changed() override;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class CodeConvLstmAutoencoder final : public TorchModelOf<CodeConvLstmConfig> {
 public:
  static constexpr std::string_view kArchitecture = "convlstm_code";

  explicit CodeConvLstmAutoencoder(CodeConvLstmConfig config = {}, std::uint64_t seed = 0);
  ~CodeConvLstmAutoencoder() override;

  /// The reconstruction of all T frames, in clip order. Throws vemx::InvalidArgument on a wrong clip.
  Clip reconstruct(const Clip& clip);
  /// Multiply-adds of one clip's forward pass, as FLOPs (x2).
  double forward_gflop() const;

  // NoveltyModel: as ConvLstmAutoencoder's; learn() is one Adam step on the clips' mean MSE.
  ClipScore score(const Clip& clip, const SsimConfig& ssim = {}) override;
  double learn(const std::vector<Clip>& clips) override;

 private:
  torch::nn::Module& module() const override;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class VaeBaseline final : public TorchModelOf<VaeConfig> {
 public:
  static constexpr std::string_view kArchitecture = "vae";

  explicit VaeBaseline(VaeConfig config = {}, std::uint64_t seed = 0);
  ~VaeBaseline() override;

  /// The reconstruction of one frame from the latent mean (deterministic).
  GreyImage reconstruct(const GreyImage& frame);
  /// One Adam step; returns the loss (mse_weight * MSE + KL) before the step.
  double train_step(const GreyImage& frame);
  /// One Adam step on the frames as one batch (MSE over all of them, KL averaged over them); returns the
  /// loss before the step. Throws vemx::InvalidArgument when `frames` is empty.
  double train_step(const std::vector<GreyImage>& frames);
  double forward_gflop() const;

  // NoveltyModel: a clip of one frame (the newest camera frame); score() is its SSIM against reconstruct();
  // learn() is train_step() on the clips' frames as one batch.
  ClipScore score(const Clip& clip, const SsimConfig& ssim = {}) override;
  double learn(const std::vector<Clip>& clips) override;

 private:
  torch::nn::Module& module() const override;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Once per process: one LibTorch thread and the allocator settings DESIGN.md measured (1.3-2x).
void configure_torch_runtime();

}  // namespace vemx::memory
