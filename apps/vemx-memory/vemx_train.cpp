// vemx-train: drives the simulated robot through a world with exploratory motion (or reads a real
// environment's footage: a video, a bag's camera topic), trains the episodic memory on its camera clips until
// held-out clips reach an SSIM (the paper: 0.95 in an empty world), and saves the checkpoint with its manifest.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <random>

#include "camera_options.hpp"
#include "checkpoint.hpp"
#include "footage.hpp"
#include "vemx/common/atomic_file.hpp"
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

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  CLI::App app{"vemx-train: train the episodic memory on clips of a simulated drive and save a checkpoint"};
  std::string world_name = "eight_rooms_empty", model_name = "convlstm", out, store_dir, tag, init;
  double until_ssim = 0.95, learning_rate = 0.0;
  int max_steps = 20000, eval_every = 200, held_out = 40, size = 64;
  std::uint64_t seed = 0;
  bool no_layer_norm = false;
  const memory::NoveltyModelRegistry& registry = memory::novelty_models();
  app.add_option("--world", world_name, "shipped world or world file (default eight_rooms_empty, the paper's training world)");
  std::string video, bag, topic, range;
  app.add_option("--video", video, "train on a video's frames instead of a simulated drive (the paper's real-world protocol)");
  app.add_option("--mcap", bag, "train on a bag's camera frames (ros2 bag's MCAP, a vemx recording) instead of a simulated drive");
  app.add_option("--topic", topic, "--mcap: the camera topic (default: the bag's only one)");
  app.add_option("--frames", range, "--video, --mcap: only frames A:B (from 0, B excluded); the last 15% of them are held out");
  app.add_option("--model", model_name, one_of(registry.architectures(), "or") + " (default convlstm)")
      ->check(CLI::IsMember(registry.architectures()));
  app.add_option("--until-ssim", until_ssim, "stop once held-out clips reach this mean SSIM (default 0.95)")->check(CLI::Range(0.0, 1.0));
  app.add_option("--max-steps", max_steps, "stop after this many training steps")->check(CLI::Range(1, 10000000));
  app.add_option("--seed", seed, "seed of the training drive (the held-out drive uses seed + 1000)");
  app.add_option("--size", size, "square frame size (default 64)")->check(CLI::IsMember({64, 128, 256}));
  memory::tools::CameraOptions camera;
  camera.add_to(app);
  app.add_option("--learning-rate", learning_rate, "Adam's learning rate (default: the architecture's, " + default_learning_rates(registry) + ")");
  app.add_option("--eval-every", eval_every, "steps between held-out evaluations")->check(CLI::Range(1, 1000000));
  app.add_option("--held-out", held_out, "held-out clips")->check(CLI::Range(1, 10000));
  app.add_flag("--no-layer-norm", no_layer_norm, "ConvLSTM without its LayerNorms");
  app.add_option("--init", init, "continue from this checkpoint of the --model architecture (its hyperparameters; recorded as the parent)");
  app.add_option("--out", out, "checkpoint file to write (the manifest goes beside it as .json)")->required();
  app.add_option("--store", store_dir, "also put the checkpoint into this model store");
  app.add_option("--tag", tag, "tag it there (e.g. baseline-convlstm)");
  return tool::run(
      "vemx-train", app, argc, argv,
      [&] {
    if (!tag.empty() && store_dir.empty()) throw UsageError("--tag: needs --store");
    if (!video.empty() && !bag.empty()) throw UsageError("--video, --mcap: give one");
    const bool real = !video.empty() || !bag.empty();
    if (!real && !range.empty()) throw UsageError("--frames: only with --video or --mcap");
    if (real && !camera.is_default()) throw UsageError(camera.changed_option() + ": a simulated drive's camera, not with --video or --mcap");
    if (!topic.empty() && bag.empty()) throw UsageError("--topic: only with --mcap");
    if (real && app.get_option("--world")->count() > 0) throw UsageError("--world: a simulated drive, not with --video or --mcap");
    if (fs::path(out).has_parent_path()) fs::create_directories(fs::path(out).parent_path());
    const std::optional<sim::World> world = real ? std::nullopt : std::optional<sim::World>(sim::load_world(world_name));
    std::string command;
    for (int i = 0; i < argc; ++i) command += (i ? " " : "") + std::string(i == 0 ? fs::path(argv[0]).filename().string() : argv[i]);

    // The flags as hyperparameters: keys the architecture does not have are ignored (--no-layer-norm for the vae).
    nlohmann::json overrides = nlohmann::json::object();
    if (learning_rate > 0) overrides["learning_rate"] = learning_rate;
    std::unique_ptr<memory::NoveltyModel> model;
    std::string parent;
    if (!init.empty()) {
      try {
        memory::tools::LoadedCheckpoint loaded = memory::tools::load_checkpoint(init, model_name, overrides);
        model = std::move(loaded.model);
        parent = loaded.manifest.id;
      } catch (const memory::tools::CheckpointError& e) {
        throw UsageError(e.what());
      }
      if (model->frame_width() != size) throw UsageError("--size: the --init checkpoint takes " + std::to_string(model->frame_width()));
    } else {
      nlohmann::json hyperparameters = overrides;
      hyperparameters["size"] = size;
      if (no_layer_norm) hyperparameters["layer_norm"] = false;
      model = registry.create(model_name, hyperparameters, seed);
    }
    const int frames = model->frames_per_clip();

    // The drive's clips are 10 frames; the model learns and is scored on its own clip, their newest frames
    // (the ConvLSTM the whole clip, the VAE the newest frame).
    auto model_clip = [&](const memory::Clip& clip) {
      if (int(clip.size()) < frames) throw UsageError("--model: its clips of " + std::to_string(frames) + " frames are longer than the drive's");
      return memory::Clip(clip.end() - frames, clip.end());
    };
    std::optional<Footage> footage;
    if (real) footage = read_footage(video, bag, topic, range, size, frames);
    std::vector<memory::Clip> evaluation;
    std::string held_out_source, training_source;
    if (footage) {
      // Up to --held-out windows spread evenly over the held-out frames.
      const std::size_t windows = footage->end - footage->split - std::size_t(frames) + 1, n = std::min<std::size_t>(std::size_t(held_out), windows);
      for (std::size_t i = 0; i < n; ++i) evaluation.push_back(footage->window(footage->split + (n == 1 ? 0 : i * (windows - 1) / (n - 1)), frames));
      training_source = footage->source + " frames " + std::to_string(footage->first) + ":" + std::to_string(footage->split);
      held_out_source = footage->source + " frames " + std::to_string(footage->split) + ":" + std::to_string(footage->end);
    } else {
      // A held-out clip each 2.5 s of the drive (25 ticks at 10 Hz).
      for (const sim::ImageClip& clip : sim::drive_clips(*world, seed + 1000, held_out, camera.ticks(2.5), camera.camera(size), camera.hz))
        evaluation.push_back(model_clip(memory::to_grey(clip)));
      const std::string of_camera = camera.is_default() ? "" : ", " + camera.describe();
      training_source = world->name + of_camera;
      held_out_source = world->name + " drive seed " + std::to_string(seed + 1000) + of_camera;
    }
    std::vector<double> held_out_scores;  // of the latest evaluation, which the threshold is derived from
    auto held_out_ssim = [&] {
      held_out_scores.clear();
      double sum = 0.0;
      for (const memory::Clip& clip : evaluation) sum += held_out_scores.emplace_back(model->score(clip).ssim);
      return sum / double(evaluation.size());
    };

    std::optional<sim::DriveClips> drive;
    if (world) drive.emplace(*world, seed, camera.camera(size), camera.hz);
    std::mt19937_64 pick(seed);  // footage: which training window each step takes
    auto next_clip = [&]() -> std::optional<memory::Clip> {
      if (footage) return footage->window(footage->first + pick() % (footage->split - footage->first - std::size_t(frames) + 1), frames);
      const std::optional<sim::ImageClip> next = drive->tick();
      if (!next) return std::nullopt;
      return model_clip(memory::to_grey(*next));
    };
    const auto start = std::chrono::steady_clock::now();
    int step = 0;
    double loss = 0.0, score = held_out_ssim();
    std::printf("vemx-train: %s on %s, held out %s: SSIM %.4f before training, until %.3f or %d steps\n", model_name.c_str(), training_source.c_str(),
                held_out_source.c_str(), score, until_ssim, max_steps);
    while (step < max_steps && score < until_ssim) {
      const std::optional<memory::Clip> next = next_clip();
      if (!next) continue;
      loss = model->learn({*next});
      ++step;
      if (step % eval_every == 0 || step == max_steps) {
        score = held_out_ssim();
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const int filled = int(30.0 * step / max_steps);
        std::printf("\r  [%-30s] step %6d  loss %.5f  held-out SSIM %.4f  %.1f clips/s ", std::string(std::size_t(filled), '#').c_str(), step, loss,
                    score, step / elapsed);
        std::fflush(stdout);
      }
    }
    std::printf("\n");

    model_store::Manifest manifest;
    manifest.architecture = model_name;
    manifest.input_size = size;
    manifest.training_world = training_source;
    manifest.steps = step;
    manifest.parent = parent;
    manifest.final_ssim = score;
    if (evaluation.size() >= 2)
      manifest.novelty_threshold = memory::tools::threshold_record(memory::summarize_held_out(held_out_scores), held_out_source);
    manifest.created_utc = model_store::utc_now();
    manifest.command = command;
    manifest.hyperparameters = model->hyperparameters();
    const std::vector<char> weights = model->save_weights();
    manifest.id = model_store::sha256_hex(weights.data(), weights.size());
    if (!store_dir.empty()) {
      model_store::ModelStore store(store_dir, &memory::is_architecture);
      store.put(weights, manifest);
      if (!tag.empty()) store.tag(manifest.id, tag);
    }
    write_file_atomically(out, std::string_view(weights.data(), weights.size()));
    write_file_atomically(out + ".json", model_store::to_json(manifest).dump(2) + "\n");
    std::printf("vemx-train: %d steps, held-out SSIM %.4f%s; wrote %s\n", step, score, score >= until_ssim ? " (reached)" : " (not reached)",
                out.c_str());
    return tool::kExitOk;
      },
      {tool::exit_rule<sim::WorldError>(tool::kExitUsage)});
}
