// vemx-train: drives the simulated robot through a world with exploratory motion (or reads a real
// environment's footage: a video, a bag's camera topic), trains the episodic memory on its camera clips until
// held-out clips reach an SSIM (the paper: 0.95 in an empty world), and saves the checkpoint with its manifest.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <random>

#include "camera_options.hpp"
#include "checkpoint.hpp"
#include "footage.hpp"
#include "vemx/common/atomic_file.hpp"
#include "vemx/common/clock.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/model_store/sha256.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/sim_backend/drive.hpp"

namespace fs = std::filesystem;
using namespace vemx;

namespace {

using tool::UsageError;

/// "a, b or c".
std::string one_of(const std::vector<std::string>& names, const char* last) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i == 0 ? "" : i + 1 == names.size() ? std::string(" ") + last + " " : ", ") + names[i];
  return out;
}

/// "convlstm 0.0001, vae 0.0005": each architecture's default learning rate, from its hyperparameters.
std::string default_learning_rates(const memory::NoveltyModelRegistry& registry) {
  std::string out;
  for (const std::string& name : registry.architectures())
    for (const memory::Hyperparameter& h : registry.at(name).hyperparameters)
      if (h.key == "learning_rate") out += (out.empty() ? "" : ", ") + name + " " + h.default_value;
  return out;
}

/// Clips of a real environment's footage, as the paper trained on its robot's video: every window of
/// `frames` consecutive frames in the range, the last 15% of the range (at least one clip's worth) held out
/// and never trained on; training takes a window of the rest at random at each step.
struct Footage {
  std::string source;                         ///< "video vtest.avi" or "mcap run.mcap topic /camera/image_raw"
  std::size_t first = 0, split = 0, end = 0;  ///< the range [first, end): trained on [first, split), held out [split, end)
  std::vector<memory::GreyImage> frames;      ///< all of the input's
  memory::Clip window(std::size_t start, int length) const {
    return memory::Clip(frames.begin() + std::ptrdiff_t(start), frames.begin() + std::ptrdiff_t(start) + length);
  }
};

Footage read_footage(const std::string& video, const std::string& bag, const std::string& topic, const std::string& range, int size, int frames) {
  Footage f;
  if (!video.empty()) {
    f.frames = memory::tools::video_frames(video, size);
    f.source = "video " + fs::path(video).filename().string();
  } else {
    memory::tools::BagFootage footage = memory::tools::bag_frames(bag, topic, size);
    f.frames = std::move(footage.frames);
    f.source = "mcap " + fs::path(bag).filename().string() + " topic " + footage.topic;
  }
  std::tie(f.first, f.end) =
      range.empty() ? std::pair<std::size_t, std::size_t>{0, f.frames.size()} : memory::tools::frame_range(range, f.frames.size(), "--frames");
  const std::size_t length = f.end - f.first, held = std::max<std::size_t>(std::size_t(frames), length * 15 / 100);
  if (length < held + std::size_t(frames))
    throw UsageError("--frames: " + std::to_string(length) + " frames, too few to train on and hold " + std::to_string(held) + " out (at least " +
                     std::to_string(held + std::size_t(frames)) + ")");
  f.split = f.end - held;
  return f;
}

/// vemx-train's options.
struct TrainArgs {
  std::string world_name = "eight_rooms_empty", model_name = "convlstm", out, store_dir, tag, init;
  double until_ssim = 0.95, learning_rate = 0.0;
  int max_steps = 20000, eval_every = 200, held_out = 40, size = 64;
  std::uint64_t seed = 0;
  bool no_layer_norm = false;
  std::string video, bag, topic, range;
  memory::tools::CameraOptions camera;
  bool real() const { return !video.empty() || !bag.empty(); }  ///< footage of a real environment, not a simulated drive
};

void add_options(CLI::App& app, TrainArgs& a, const memory::NoveltyModelRegistry& registry) {
  app.add_option("--world", a.world_name, "shipped world or world file (default eight_rooms_empty, the paper's training world)");
  app.add_option("--video", a.video, "train on a video's frames instead of a simulated drive (the paper's real-world protocol)");
  app.add_option("--mcap", a.bag, "train on a bag's camera frames (ros2 bag's MCAP, a vemx recording) instead of a simulated drive");
  app.add_option("--topic", a.topic, "--mcap: the camera topic (default: the bag's only one)");
  app.add_option("--frames", a.range, "--video, --mcap: only frames A:B (from 0, B excluded); the last 15% of them are held out");
  app.add_option("--model", a.model_name, one_of(registry.architectures(), "or") + " (default convlstm)")
      ->check(CLI::IsMember(registry.architectures()));
  app.add_option("--until-ssim", a.until_ssim, "stop once held-out clips reach this mean SSIM (default 0.95)")->check(CLI::Range(0.0, 1.0));
  app.add_option("--max-steps", a.max_steps, "stop after this many training steps")->check(CLI::Range(1, 10000000));
  app.add_option("--seed", a.seed, "seed of the training drive (the held-out drive uses seed + 1000)");
  app.add_option("--size", a.size, "square frame size (default 64)")->check(CLI::IsMember({64, 128, 256}));
  a.camera.add_to(app);
  app.add_option("--learning-rate", a.learning_rate, "Adam's learning rate (default: the architecture's, " + default_learning_rates(registry) + ")");
  app.add_option("--eval-every", a.eval_every, "steps between held-out evaluations")->check(CLI::Range(1, 1000000));
  app.add_option("--held-out", a.held_out, "held-out clips")->check(CLI::Range(1, 10000));
  app.add_flag("--no-layer-norm", a.no_layer_norm, "ConvLSTM without its LayerNorms");
  app.add_option("--init", a.init, "continue from this checkpoint of the --model architecture (its hyperparameters; recorded as the parent)");
  app.add_option("--out", a.out, "checkpoint file to write (the manifest goes beside it as .json)")->required();
  app.add_option("--store", a.store_dir, "also put the checkpoint into this model store");
  app.add_option("--tag", a.tag, "tag it there (e.g. baseline-convlstm)");
}

/// The combinations of options that CLI11 cannot refuse by itself.
void check_options(CLI::App& app, const TrainArgs& a) {
  if (!a.tag.empty() && a.store_dir.empty()) throw UsageError("--tag: needs --store");
  if (!a.video.empty() && !a.bag.empty()) throw UsageError("--video, --mcap: give one");
  if (!a.real() && !a.range.empty()) throw UsageError("--frames: only with --video or --mcap");
  if (a.real() && !a.camera.is_default()) throw UsageError(a.camera.changed_option() + ": a simulated drive's camera, not with --video or --mcap");
  if (!a.topic.empty() && a.bag.empty()) throw UsageError("--topic: only with --mcap");
  if (a.real() && app.get_option("--world")->count() > 0) throw UsageError("--world: a simulated drive, not with --video or --mcap");
}

/// The command line as the manifest records it: the program's file name, then its arguments.
std::string command_line(int argc, char** argv) {
  std::string command;
  for (int i = 0; i < argc; ++i) command += (i ? " " : "") + std::string(i == 0 ? fs::path(argv[0]).filename().string() : argv[i]);
  return command;
}

/// The model training starts from: a new one, or the --init checkpoint (its id the parent).
struct StartingModel {
  std::unique_ptr<memory::NoveltyModel> model;
  std::string parent;
};

StartingModel starting_model(const TrainArgs& a, const memory::NoveltyModelRegistry& registry) {
  // The flags as hyperparameters: keys the architecture does not have are ignored (--no-layer-norm for the vae).
  nlohmann::json overrides = nlohmann::json::object();
  if (a.learning_rate > 0) overrides["learning_rate"] = a.learning_rate;
  StartingModel start;
  if (!a.init.empty()) {
    try {
      memory::tools::LoadedCheckpoint loaded = memory::tools::load_checkpoint(a.init, a.model_name, overrides);
      start.model = std::move(loaded.model);
      start.parent = loaded.manifest.id;
    } catch (const memory::tools::CheckpointError& e) {
      throw UsageError(e.what());
    }
    if (start.model->frame_width() != a.size) throw UsageError("--size: the --init checkpoint takes " + std::to_string(start.model->frame_width()));
  } else {
    nlohmann::json hyperparameters = overrides;
    hyperparameters["size"] = a.size;
    if (a.no_layer_norm) hyperparameters["layer_norm"] = false;
    start.model = registry.create(a.model_name, hyperparameters, a.seed);
  }
  return start;
}

/// The drive's clips are 10 frames; the model learns and is scored on its own clip, their newest frames
/// (the ConvLSTM the whole clip, the VAE the newest frame).
memory::Clip model_clip(const memory::Clip& clip, int frames) {
  if (int(clip.size()) < frames) throw UsageError("--model: its clips of " + std::to_string(frames) + " frames are longer than the drive's");
  return memory::Clip(clip.end() - frames, clip.end());
}

/// The held-out clips the model is scored on, and what the manifest says of them and of the training clips.
struct HeldOut {
  std::vector<memory::Clip> clips;
  std::string source, training_source;
  std::vector<double> scores;  // of the latest evaluation, which the threshold is derived from

  double ssim(memory::NoveltyModel& model) {
    scores.clear();
    double sum = 0.0;
    for (const memory::Clip& clip : clips) sum += scores.emplace_back(model.score(clip).ssim);
    return sum / double(clips.size());
  }
};

HeldOut held_out_clips(const TrainArgs& a, const std::optional<Footage>& footage, const std::optional<sim::World>& world, int frames) {
  HeldOut h;
  if (footage) {
    // Up to --held-out windows spread evenly over the held-out frames.
    const std::size_t windows = footage->end - footage->split - std::size_t(frames) + 1, n = std::min<std::size_t>(std::size_t(a.held_out), windows);
    for (std::size_t i = 0; i < n; ++i) h.clips.push_back(footage->window(footage->split + (n == 1 ? 0 : i * (windows - 1) / (n - 1)), frames));
    h.training_source = footage->source + " frames " + std::to_string(footage->first) + ":" + std::to_string(footage->split);
    h.source = footage->source + " frames " + std::to_string(footage->split) + ":" + std::to_string(footage->end);
  } else {
    // A held-out clip each 2.5 s of the drive (25 ticks at 10 Hz).
    for (const sim::ImageClip& clip : sim::drive_clips(*world, a.seed + 1000, a.held_out, a.camera.ticks(2.5), a.camera.camera(a.size), a.camera.hz))
      h.clips.push_back(model_clip(memory::to_grey(clip), frames));
    const std::string of_camera = a.camera.is_default() ? "" : ", " + a.camera.describe();
    h.training_source = world->name + of_camera;
    h.source = world->name + " drive seed " + std::to_string(a.seed + 1000) + of_camera;
  }
  return h;
}

struct Trained {
  int steps = 0;
  double ssim = 0.0;  ///< held out, at the last evaluation
};

/// Trains on `next_clip`'s clips until the held-out SSIM reaches --until-ssim or --max-steps, showing progress.
Trained train(const TrainArgs& a, memory::NoveltyModel& model, HeldOut& held_out, const std::function<std::optional<memory::Clip>()>& next_clip) {
  const auto start = std::chrono::steady_clock::now();
  int step = 0;
  double loss = 0.0, score = held_out.ssim(model);
  std::printf("vemx-train: %s on %s, held out %s: SSIM %.4f before training, until %.3f or %d steps\n", a.model_name.c_str(),
              held_out.training_source.c_str(), held_out.source.c_str(), score, a.until_ssim, a.max_steps);
  while (step < a.max_steps && score < a.until_ssim) {
    const std::optional<memory::Clip> next = next_clip();
    if (!next) continue;
    loss = model.learn({*next});
    ++step;
    if (step % a.eval_every == 0 || step == a.max_steps) {
      score = held_out.ssim(model);
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const int filled = int(30.0 * step / a.max_steps);
      std::printf("\r  [%-30s] step %6d  loss %.5f  held-out SSIM %.4f  %.1f clips/s ", std::string(std::size_t(filled), '#').c_str(), step, loss,
                  score, step / elapsed);
      std::fflush(stdout);
    }
  }
  std::printf("\n");
  return {step, score};
}

/// Writes the checkpoint and its manifest to --out, and into --store (tagged --tag) when given.
void save_checkpoint(const TrainArgs& a, const memory::NoveltyModel& model, const HeldOut& held_out, const Trained& trained,
                     const std::string& parent, const std::string& command) {
  model_store::Manifest manifest;
  manifest.architecture = a.model_name;
  manifest.input_size = a.size;
  manifest.training_world = held_out.training_source;
  manifest.steps = trained.steps;
  manifest.parent = parent;
  manifest.final_ssim = trained.ssim;
  if (held_out.clips.size() >= 2)
    manifest.novelty_threshold = memory::tools::threshold_record(memory::summarize_held_out(held_out.scores), held_out.source);
  manifest.created_utc = utc_now();
  manifest.command = command;
  manifest.hyperparameters = model.hyperparameters();
  const std::vector<char> weights = model.save_weights();
  manifest.id = model_store::sha256_hex(weights.data(), weights.size());
  if (!a.store_dir.empty()) {
    model_store::ModelStore store(a.store_dir, &memory::is_architecture);
    store.put(weights, manifest);
    if (!a.tag.empty()) store.tag(manifest.id, a.tag);
  }
  write_file_atomically(a.out, std::string_view(weights.data(), weights.size()));
  write_file_atomically(a.out + ".json", model_store::to_json(manifest).dump(2) + "\n");
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  CLI::App app{"vemx-train: train the episodic memory on clips of a simulated drive and save a checkpoint"};
  const memory::NoveltyModelRegistry& registry = memory::novelty_models();
  TrainArgs a;
  add_options(app, a, registry);
  return tool::run(
      "vemx-train", app, argc, argv,
      [&] {
    check_options(app, a);
    if (fs::path(a.out).has_parent_path()) fs::create_directories(fs::path(a.out).parent_path());
    const std::optional<sim::World> world = a.real() ? std::nullopt : std::optional<sim::World>(sim::load_world(a.world_name));
    const std::string command = command_line(argc, argv);
    const StartingModel start = starting_model(a, registry);
    memory::NoveltyModel& model = *start.model;
    const int frames = model.frames_per_clip();
    std::optional<Footage> footage;
    if (a.real()) footage = read_footage(a.video, a.bag, a.topic, a.range, a.size, frames);
    HeldOut held_out = held_out_clips(a, footage, world, frames);

    std::optional<sim::DriveClips> drive;
    if (world) drive.emplace(*world, a.seed, a.camera.camera(a.size), a.camera.hz);
    std::mt19937_64 pick(a.seed);  // footage: which training window each step takes
    auto next_clip = [&]() -> std::optional<memory::Clip> {
      if (footage) return footage->window(footage->first + pick() % (footage->split - footage->first - std::size_t(frames) + 1), frames);
      const std::optional<sim::ImageClip> next = drive->tick();
      if (!next) return std::nullopt;
      return model_clip(memory::to_grey(*next), frames);
    };
    const Trained trained = train(a, model, held_out, next_clip);
    save_checkpoint(a, model, held_out, trained, start.parent, command);
    std::printf("vemx-train: %d steps, held-out SSIM %.4f%s; wrote %s\n", trained.steps, trained.ssim,
                trained.ssim >= a.until_ssim ? " (reached)" : " (not reached)", a.out.c_str());
    return tool::kExitOk;
      },
      {tool::exit_rule<sim::WorldError>(tool::kExitUsage)});
}
