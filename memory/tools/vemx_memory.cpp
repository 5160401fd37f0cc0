// vemx-memory: SSIM of two images, and the episodic memory's speed.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include "vemx/memory/models.hpp"

using namespace vemx;

namespace {

constexpr int kExitUsage = 2;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

memory::GreyImage read_grey(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw UsageError("cannot read image '" + path + "'");
  if (image.channels() != 1 || image.depth() != CV_8U) throw UsageError("image '" + path + "': SSIM takes 8-bit grey images");
  memory::GreyImage grey{image.cols, image.rows, std::vector<float>(std::size_t(image.cols) * std::size_t(image.rows))};
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) grey.pixels[std::size_t(r) * std::size_t(image.cols) + std::size_t(c)] = image.at<std::uint8_t>(r, c) / 255.0f;
  return grey;
}

int cmd_ssim(const std::string& a, const std::string& b, const std::string& mode) {
  memory::SsimConfig config;
  try {
    config.mode = memory::ssim_mode_from_string(mode);
    std::printf("%.10f\n", memory::ssim(read_grey(a), read_grey(b), config));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return 0;
}

template <typename F>
double rate_hz(int count, F&& body) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < count; ++i) body();
  return count / std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int cmd_bench(bool json_only, bool layer_norm) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> pixel(0.0f, 1.0f);
  auto frame = [&] {
    memory::GreyImage f{64, 64, std::vector<float>(64 * 64)};
    for (float& p : f.pixels) p = pixel(rng);
    return f;
  };
  memory::Clip clip;
  for (int i = 0; i < 10; ++i) clip.push_back(frame());

  memory::ConvLstmConfig convlstm_config;
  convlstm_config.layer_norm = layer_norm;
  memory::ConvLstmAutoencoder convlstm(convlstm_config);
  for (int i = 0; i < 5; ++i) convlstm.reconstruct(clip), convlstm.train_step(clip);  // warm-up
  const double infer_hz = rate_hz(100, [&] { convlstm.reconstruct(clip); });
  const double train_hz = rate_hz(30, [&] { convlstm.train_step(clip); });
  convlstm.set_profiling(true);
  const int profiled = 30;
  for (int i = 0; i < profiled; ++i) convlstm.reconstruct(clip);
  nlohmann::json layers = nlohmann::json::array();
  for (const memory::LayerTime& t : convlstm.layer_times()) {
    const double ms = 1e3 * t.seconds / profiled;
    layers.push_back({{"layer", t.layer}, {"ms", ms}, {"gflop", t.gflop}, {"gflop_per_s", t.gflop / (ms / 1e3)}});
  }

  memory::VaeBaseline vae;
  const memory::GreyImage one = clip.front();
  for (int i = 0; i < 5; ++i) vae.reconstruct(one), vae.train_step(one);
  const double vae_infer_hz = rate_hz(200, [&] { vae.reconstruct(one); });
  const double vae_train_hz = rate_hz(100, [&] { vae.train_step(one); });

  const double gflop = convlstm.forward_gflop();
  nlohmann::json result = {
      {"input", "64x64 grey, batch 1, one thread"},
      {"convlstm_layer_norm", layer_norm},
      {"convlstm_infer_hz", infer_hz},
      {"convlstm_train_hz", train_hz},
      {"convlstm_gflop_per_clip", gflop},
      {"convlstm_infer_gflop_per_s", gflop * infer_hz},
      {"convlstm_train_gflop_per_s", 3.0 * gflop * train_hz},  // forward plus a backward of about twice its cost
      {"convlstm_parameters", convlstm.parameter_count()},
      {"convlstm_layers", layers},
      {"vae_infer_hz", vae_infer_hz},
      {"vae_train_hz", vae_train_hz},
      {"vae_gflop_per_frame", vae.forward_gflop()},
      {"vae_parameters", vae.parameter_count()}};
  if (!json_only) {
    std::printf("vemx-memory bench (64x64, batch 1, one thread)\n  convlstm: %.1f Hz inference, %.1f Hz training, %.2f GFLOP per clip, "
                "%.1f GFLOP/s in inference\n  vae: %.1f Hz inference, %.1f Hz training\n",
                infer_hz, train_hz, gflop, gflop * infer_hz, vae_infer_hz, vae_train_hz);
  }
  std::cout << result.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx-memory: SSIM of two images, and the episodic memory's speed"};
  app.require_subcommand(1);
  std::string a, b, mode = "gaussian";
  bool json_only = false, no_layer_norm = false;
  auto* ssim = app.add_subcommand("ssim", "print the SSIM of two grey images of one size, a plain number");
  ssim->add_option("A", a, "first image (8-bit grey PNG)")->required();
  ssim->add_option("B", b, "second image")->required();
  ssim->add_option("--mode", mode, "gaussian (default) or skimage");
  auto* bench = app.add_subcommand("bench", "time the ConvLSTM autoencoder and the VAE at 64x64 on one thread");
  bench->add_flag("--json", json_only, "print only the JSON object");
  bench->add_flag("--no-layer-norm", no_layer_norm, "time the ConvLSTM without its LayerNorms");
  try {
    app.parse(argc, argv);
    if (ssim->parsed()) return cmd_ssim(a, b, mode);
    if (bench->parsed()) return cmd_bench(json_only, !no_layer_norm);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "vemx-memory: " << e.what() << "\nRun with --help for usage.\n";
    return kExitUsage;
  } catch (const UsageError& e) {
    std::cerr << "vemx-memory: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "vemx-memory: error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
