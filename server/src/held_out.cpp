#include <map>
#include <mutex>

#include "vemx/explorer/visual_memory.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/novelty_threshold.hpp"
#include "vemx/server/memory_registry.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace vemx::server {

namespace {
constexpr int kHeldOutClips = 40;  // vemx-memory threshold's and vemx-train's count

const std::vector<memory::Clip>& held_out_clips(int size) {
  static std::mutex mutex;
  static std::map<int, std::vector<memory::Clip>> by_size;
  std::lock_guard lock(mutex);
  auto it = by_size.find(size);
  if (it == by_size.end()) it = by_size.emplace(size, sim_host::held_out_clips(kHeldOutClips, size)).first;
  return it->second;
}
}  // namespace

std::optional<HeldOutMeasure> measure_on_held_out_drive(const model_store::Manifest& manifest, const std::vector<char>& weights) {
  const explorer::ModelCheckpoint checkpoint{manifest.id, manifest.architecture, manifest.hyperparameters, weights, std::nullopt, {}};
  const memory::ClipShape shape = explorer::clip_shape_of(checkpoint);
  if (shape.width != shape.height) return std::nullopt;  // the drives render square frames
  std::unique_ptr<memory::NoveltyModel> model = memory::novelty_models().load(manifest.architecture, manifest.hyperparameters, weights);
  std::vector<double> scores;
  for (const memory::Clip& clip : held_out_clips(shape.width))
    scores.push_back(model->score(memory::Clip(clip.end() - model->frames_per_clip(), clip.end())).ssim);
  const memory::HeldOutSsim held_out = memory::summarize_held_out(scores);
  const std::string clips = std::string(sim_host::kBaselineWorld) + " drive seed " + std::to_string(sim_host::kHeldOutDriveSeed);
  return HeldOutMeasure{held_out.mean, model_store::NoveltyThreshold{memory::novelty_threshold(held_out), memory::novelty_threshold_rule(held_out),
                                                                     clips, held_out.mean, held_out.stddev}};
}

}  // namespace vemx::server
