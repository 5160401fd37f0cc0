#pragma once
// The episodic memory's network as a plugin: NoveltyModel is what every architecture implements (a clip in,
// its reconstruction and per-frame SSIM out; one training step; weights to and from a PyTorch-readable
// archive; hyperparameters to the manifest), and the registry (novelty_models()) knows every architecture
// by its name, the manifest's "architecture": its hyperparameters (keys, types, defaults, ranges), how to
// make a model from a manifest, and the tensors of its weights archive. Explorer, model store, server and
// the tools ask the registry; adding an architecture touches memory/ (and its tests, and the architecture's
// section of proto/PROTOCOL.md, which tests/memory/architectures_doc_test.cpp holds to the registry) only.
// Torch-free, like every public header of memory/ (the models are pimpl'd, LibTorch stays in memory/src).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "vemx/memory/ssim.hpp"

namespace vemx::memory {

/// Grey frames in time order, oldest first.
using Clip = std::vector<GreyImage>;

struct ClipScore {
  double ssim = 0.0;               ///< mean over the frames
  std::vector<double> frame_ssim;  ///< oldest frame first
  /// Per frame (oldest first), the SSIM down each column of the frame's cropped region (ssim_profile):
  /// the SSIM by direction across the camera's view, left to right.
  std::vector<std::vector<double>> frame_columns;
  Clip reconstruction;
};

/// SSIM of each frame against its reconstruction, and their mean.
ClipScore score_reconstruction(const Clip& clip, Clip reconstruction, const SsimConfig& ssim);

/// One tensor of a weights archive: its key in the archive's dict and its shape.
struct TensorShape {
  std::string name;
  std::vector<std::int64_t> shape;
  bool operator==(const TensorShape&) const = default;
};

/// The clips a model takes: `frames` grey frames of width x height pixels.
struct ClipShape {
  int frames = 0;
  int width = 0;
  int height = 0;
  bool operator==(const ClipShape&) const = default;
};

/// A network that scores clips by how well it reconstructs them. One model belongs to one thread at a time,
/// except where a method says otherwise. Refusals are typed (vemx/common/errors.hpp): vemx::InvalidArgument
/// naming the field for a clip or hyperparameter that does not fit, vemx::IncompatibleModel for weights.
class NoveltyModel {
 public:
  virtual ~NoveltyModel() = default;

  /// The registry's name for it, the manifest's "architecture": "convlstm", "vae".
  virtual std::string_view architecture() const = 0;
  /// The clip score() and learn() take: frames_per_clip() frames of frame_width() x frame_height().
  virtual int frames_per_clip() const = 0;
  virtual int frame_width() const = 0;
  virtual int frame_height() const = 0;
  ClipShape clip_shape() const { return {frames_per_clip(), frame_width(), frame_height()}; }

  /// The clip's reconstruction and the SSIM of each of its frames against it (frame_ssim and reconstruction
  /// have frames_per_clip() entries). Deterministic for given weights.
  virtual ClipScore score(const Clip& clip, const SsimConfig& ssim = {}) = 0;
  /// One optimiser step on the clips as one batch; returns the loss before the step (the architecture's
  /// own loss). Throws vemx::InvalidArgument, changing nothing, when `clips` is empty or a clip does not fit.
  virtual double learn(const std::vector<Clip>& clips) = 0;

  /// The hyperparameters as a manifest's "hyperparameters" object: one key per hyperparameter.
  virtual nlohmann::json hyperparameters() const = 0;
  /// The weights archive's tensors, from the network's named parameters and buffers, in their order. They
  /// never change for a model, so reading them is safe beside any other call in another thread.
  virtual std::vector<TensorShape> tensors() const = 0;
  /// The weights as a PyTorch-readable archive (torch.load gives a dict of name -> tensor).
  virtual std::vector<char> save_weights() const = 0;
  /// Loads weights saved by a model of the same architecture and hyperparameters; refuses an unreadable
  /// archive and missing, extra or mis-shaped tensors (vemx::IncompatibleModel naming the tensor), leaving
  /// the current weights untouched. The optimiser state is kept.
  virtual void load_weights(const std::vector<char>& archive) = 0;
  /// Refuses, as load_weights() would, weights that do not fit; changes nothing. Safe beside any other call.
  void check_weights(const std::vector<char>& archive) const;
  /// A model of the same architecture and hyperparameters with a copy of these weights and a fresh optimiser.
  virtual std::unique_ptr<NoveltyModel> clone() const = 0;
  /// Copies every weight from `other`, which must have the same architecture and hyperparameters that shape
  /// the tensors (vemx::IncompatibleModel otherwise); the optimiser state is left alone.
  virtual void copy_weights_from(const NoveltyModel& other) = 0;
};

/// Refuses an archive whose tensors are not exactly `expected` (names and shapes), as load_weights() does;
/// `architecture` names the model in the message ("convlstm weights: tensor 'enc1.weight' is missing").
void check_weights(const std::vector<char>& archive, const std::vector<TensorShape>& expected, std::string_view architecture);

/// One key of a manifest's "hyperparameters" object, from the model configuration's field list.
struct Hyperparameter {
  std::string key;
  std::string type;           ///< "int", "double" or "bool"
  std::string default_value;  ///< as text, the value a missing key takes: "64", "0.0001", "true"
  std::string unit;           ///< "px"; empty for counts, ratios and flags
  std::string range;          ///< the valid values, "[16, 1024]"; empty when any value of the type is valid
  std::string doc;            ///< one line
  bool operator==(const Hyperparameter&) const = default;
};

/// An architecture as the registry knows it.
struct Architecture {
  std::string name;     ///< the manifest's "architecture"
  std::string summary;  ///< one line: what the network is
  std::string rules;    ///< rules between hyperparameters beyond their ranges ("size a multiple of 8"), or empty
  /// Whether a trial may train it while it runs (lstm-learning's twins). Any model learns offline (vemx-train).
  bool learns_online = false;
  std::vector<Hyperparameter> hyperparameters;  ///< in the configuration's order
  /// The clips a model of these hyperparameters takes, read without the range checks. Throws
  /// vemx::InvalidArgument naming a key of the wrong type.
  std::function<ClipShape(const nlohmann::json& hyperparameters)> clip_shape;
  /// A model with fresh weights (from `seed`) of these hyperparameters: missing keys keep their defaults,
  /// unknown keys are ignored. Throws vemx::InvalidArgument naming a key of the wrong type or out of range.
  std::function<std::unique_ptr<NoveltyModel>(const nlohmann::json& hyperparameters, std::uint64_t seed)> create;
};

/// Every architecture, keyed by name.
class NoveltyModelRegistry {
 public:
  explicit NoveltyModelRegistry(std::vector<Architecture> architectures);

  /// The architecture of that name, or nullptr.
  const Architecture* find(std::string_view name) const;
  /// The architecture of that name; throws vemx::InvalidArgument("architecture", "'x' is neither convlstm nor vae").
  const Architecture& at(std::string_view name) const;
  /// The names, in registration order.
  std::vector<std::string> architectures() const;
  /// A fresh model (Architecture::create); throws as at() and create do.
  std::unique_ptr<NoveltyModel> create(std::string_view architecture, const nlohmann::json& hyperparameters = nlohmann::json::object(),
                                       std::uint64_t seed = 0) const;
  /// A checkpoint's model: created from its hyperparameters, its weights loaded. Throws as create() and
  /// NoveltyModel::load_weights do.
  std::unique_ptr<NoveltyModel> load(std::string_view architecture, const nlohmann::json& hyperparameters, const std::vector<char>& weights) const;
  /// Refuses, as load() would, a checkpoint that does not load; keeps nothing.
  void check(std::string_view architecture, const nlohmann::json& hyperparameters, const std::vector<char>& weights) const;
  /// The weights archive of the architecture's model with the default hyperparameters: every tensor, as
  /// the model's named parameters have it (what proto/PROTOCOL.md documents).
  std::vector<TensorShape> default_tensors(std::string_view architecture) const;

 private:
  std::vector<Architecture> architectures_;
};

/// The registry of vemx's architectures: convlstm (ConvLstmAutoencoder) and vae (VaeBaseline).
const NoveltyModelRegistry& novelty_models();
/// Whether the registry knows the architecture: the check a model store is given (model_store::ArchitectureCheck).
bool is_architecture(const std::string& name);

}  // namespace vemx::memory
