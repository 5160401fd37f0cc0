#include "vemx/memory/novelty_model.hpp"

#include <type_traits>
#include <utility>

#include "vemx/common/errors.hpp"
#include "vemx/memory/checkpoint.hpp"
#include "vemx/memory/models.hpp"

namespace vemx::memory {

ClipScore score_reconstruction(const Clip& clip, Clip reconstruction, const SsimConfig& config) {
  ClipScore score;
  for (std::size_t i = 0; i < clip.size(); ++i) {
    SsimProfile profile = ssim_profile(clip[i], reconstruction[i], config);
    score.frame_ssim.push_back(profile.ssim);
    score.frame_columns.push_back(std::move(profile.columns));
  }
  double sum = 0.0;
  for (double s : score.frame_ssim) sum += s;
  score.ssim = clip.empty() ? 0.0 : sum / double(clip.size());
  score.reconstruction = std::move(reconstruction);
  return score;
}

void NoveltyModel::check_weights(const std::vector<char>& archive) const { memory::check_weights(archive, tensors(), architecture()); }

namespace {

/// The manifest's keys of a configuration, from its field list.
template <typename C>
std::vector<Hyperparameter> hyperparameters_of() {
  std::vector<Hyperparameter> out;
  const C defaults;
  fields::for_each<C>([&](const auto& field) {
    using T = typename std::remove_cvref_t<decltype(field)>::Type;
    Hyperparameter h{field.name, fields::type_name(field), fields::to_text(field, defaults), field.unit, "", field.doc};
    if constexpr (std::is_same_v<T, int> || std::is_same_v<T, double>)
      if (field.range.bounded()) h.range = fields::interval(field.range);
    out.push_back(std::move(h));
  });
  return out;
}

/// The registry's entry of a model class: its name, configuration and clip shape are the class's own.
template <typename Model>
Architecture architecture_of(std::string summary, std::string rules, bool learns_online) {
  using Config = typename Model::Config;
  Architecture a;
  a.name = std::string(Model::kArchitecture);
  a.summary = std::move(summary);
  a.rules = std::move(rules);
  a.learns_online = learns_online;
  a.hyperparameters = hyperparameters_of<Config>();
  a.clip_shape = [](const nlohmann::json& j) { return clip_shape_of(config_from_json<Config>(j)); };
  a.create = [](const nlohmann::json& j, std::uint64_t seed) -> std::unique_ptr<NoveltyModel> {
    return std::make_unique<Model>(config_from_json<Config>(j), seed);
  };
  return a;
}

/// "neither a nor b", "none of a, b, c": what an unknown name is told.
std::string none_of(const std::vector<std::string>& names) {
  if (names.size() == 2) return "neither " + names[0] + " nor " + names[1];
  std::string out = "none of ";
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

}  // namespace

NoveltyModelRegistry::NoveltyModelRegistry(std::vector<Architecture> architectures) : architectures_(std::move(architectures)) {}

const Architecture* NoveltyModelRegistry::find(std::string_view name) const {
  for (const Architecture& a : architectures_)
    if (a.name == name) return &a;
  return nullptr;
}

const Architecture& NoveltyModelRegistry::at(std::string_view name) const {
  if (const Architecture* a = find(name)) return *a;
  throw InvalidArgument("architecture", "'" + std::string(name) + "' is " + none_of(architectures()));
}

std::vector<std::string> NoveltyModelRegistry::architectures() const {
  std::vector<std::string> names;
  for (const Architecture& a : architectures_) names.push_back(a.name);
  return names;
}

std::unique_ptr<NoveltyModel> NoveltyModelRegistry::create(std::string_view architecture, const nlohmann::json& hyperparameters,
                                                           std::uint64_t seed) const {
  return at(architecture).create(hyperparameters, seed);
}

std::unique_ptr<NoveltyModel> NoveltyModelRegistry::load(std::string_view architecture, const nlohmann::json& hyperparameters,
                                                         const std::vector<char>& weights) const {
  std::unique_ptr<NoveltyModel> model = create(architecture, hyperparameters);
  model->load_weights(weights);
  return model;
}

void NoveltyModelRegistry::check(std::string_view architecture, const nlohmann::json& hyperparameters, const std::vector<char>& weights) const {
  create(architecture, hyperparameters)->check_weights(weights);
}

std::vector<TensorShape> NoveltyModelRegistry::default_tensors(std::string_view architecture) const { return create(architecture)->tensors(); }

// The architectures, in the order the protocol lists them. A new one is a NoveltyModel class with
// kArchitecture, Config (with fields()), clip_shape_of(Config), and its line here.
const NoveltyModelRegistry& novelty_models() {
  static const NoveltyModelRegistry registry({
      architecture_of<ConvLstmAutoencoder>("the paper's ConvLSTM autoencoder: a clip of `frames` frames through a convolutional encoder to "
                                           "size/8, three ConvLSTMs (a bottleneck in the middle) and a sub-pixel decoder; MSE loss, Adam",
                                           "`size` is a multiple of 8", true),
      architecture_of<CodeConvLstmAutoencoder>(
          "the paper's published code's network (lstmAE.py): a clip of `frames` frames through 11x11 stride-4 and 5x5 stride-2 convolutions "
          "to size/8, ConvLSTMs of 64, 32 and 64 channels, the transposed convolutions back and an 11x11 sigmoid output, LayerNorm after every "
          "layer, no ReLU; MSE loss, Adam with the code's epsilon and decay",
          "`size` is a multiple of 8", true),
      architecture_of<VaeBaseline>("the paper code's CVAE baseline: the newest frame alone through a convolutional VAE (four stride-2 "
                                   "convolutions to size/16, a Gaussian latent, the mirror image back); loss mse_weight * MSE + KL, Adam",
                                   "`size` is a multiple of 16", false),
  });
  return registry;
}

bool is_architecture(const std::string& name) { return novelty_models().find(name) != nullptr; }

}  // namespace vemx::memory
