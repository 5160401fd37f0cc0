// vemx-explore: one trial in-process on the simulated robot; writes report.json and map.png.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <charconv>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>

#include "vemx/common/conditions.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/common/shipped_data.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/trial_request.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/planner/path_search.hpp"
#include "vemx/recording/trial_recording.hpp"
#include "vemx/sim_backend/world.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace fs = std::filesystem;
using namespace vemx;

namespace {

using tool::UsageError;

/// Prints a progress line each minute of robot time.
class ProgressPrinter : public explorer::TrialObserver {
 public:
  void on_event(const explorer::TrialEvent& e) override {
    if (const auto* c = std::get_if<explorer::CoverageEvent>(&e.body)) coverage_ = c->coverage_m2;
    if (const auto* r = std::get_if<explorer::RoomEvent>(&e.body); r && r->what == explorer::RoomEvent::What::explored) {
      ++rooms_;
      anomalous_ += r->anomalous;
      std::printf("  %6.1f s  explored room %s (%s)\n", e.t_s, r->room_id.c_str(), r->kind.c_str());
    }
    if (std::holds_alternative<explorer::PoseEvent>(e.body) && e.t_s >= next_line_s_) {
      std::printf("  %6.1f s  coverage %6.1f m2  rooms explored %d (%d anomalous)\n", e.t_s, coverage_, rooms_, anomalous_);
      next_line_s_ += 60.0;
    }
    std::fflush(stdout);
  }

 private:
  double coverage_ = 0.0, next_line_s_ = 60.0;
  int rooms_ = 0, anomalous_ = 0;
};

/// Ctrl-C and SIGTERM stop the trial as a server's stop does: it ends as `stopped` at its next tick, and its
/// report, map and recording are written before the exit (128 + the signal: 130 for Ctrl-C, 143 for
/// SIGTERM). A second signal ends the process at once. The handler only touches lock-free atomics.
std::atomic<int> g_signal{0};
std::atomic<explorer::Trial*> g_trial{nullptr};
static_assert(std::atomic<int>::is_always_lock_free && std::atomic<explorer::Trial*>::is_always_lock_free);

extern "C" void on_stop_signal(int signo) {
  if (g_signal.exchange(signo) != 0) std::_Exit(128 + signo);
  if (explorer::Trial* trial = g_trial.load()) trial->request_stop(explorer::Trial::StopReason::stopped);
}

void stop_on_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

/// Makes `trial` the one a signal stops, for as long as it lives; a signal that came before is applied at once.
class StoppedBySignals {
 public:
  explicit StoppedBySignals(explorer::Trial& trial) {
    g_trial.store(&trial);
    if (g_signal.load() != 0) trial.request_stop(explorer::Trial::StopReason::stopped);
  }
  ~StoppedBySignals() { g_trial.store(nullptr); }
  StoppedBySignals(const StoppedBySignals&) = delete;
  StoppedBySignals& operator=(const StoppedBySignals&) = delete;
};

/// A trial as the command line asked for it, before its robot exists.
struct TrialSetup {
  explorer::TrialConfig config;
  std::optional<explorer::ModelCheckpoint> model;
};

/// The simulator, taking shipped worlds and world files.
sim_host::SimHost& host() {
  static sim_host::SimHost instance({.allow_world_files = true});
  return instance;
}

/// The condition's checkpoint: --model, or the shipped default of its architecture.
std::optional<explorer::ModelCheckpoint> load_model(const explorer::TrialConfig& config, std::string file) {
  const std::string architecture = explorer::model_architecture(config, !file.empty());
  if (architecture.empty()) return std::nullopt;
  if (file.empty()) file = (shipped_data("models", VEMX_SHIPPED_MODELS_DIR) / (explorer::role_tag(architecture) + ".pt")).string();
  model_store::CheckpointFile checkpoint;
  try {
    checkpoint = model_store::read_checkpoint_file(file, &memory::is_architecture);
  } catch (const model_store::StoreError& e) {
    throw InvalidArgument("model", e.what());
  }
  explorer::ModelCheckpoint model = explorer::checkpoint_of(checkpoint.manifest, std::move(checkpoint.weights));
  explorer::check_model(config, model);
  return model;
}

/// The command line's trial, resolved as vemx-server resolves a StartTrial (explorer::resolve_trial); its
/// refusals name the option: "--minutes: must be positive", "--model: ...", "--set NAME: ...".
TrialSetup make_setup(const std::string& world_name, const std::string& condition, std::uint64_t seed, double minutes, bool return_to_start = false,
                      const std::string& model_file = "", const std::vector<std::string>& settings = {}) {
  explorer::TrialRequest request{world_name, condition, seed, minutes, {}, {}};
  if (return_to_start) request.settings.emplace_back("exploration.return_to_start", "true");
  for (const std::string& s : settings) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--set: '" + s + "' is not NAME=VALUE");
    request.settings.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  if (!(minutes > 0)) throw UsageError("--minutes: must be positive");  // 0 is no default here
  TrialSetup setup;
  try {
    setup.config =
        explorer::resolve_trial({}, request, {12.0, std::numeric_limits<double>::infinity(), "--set "}, [&](explorer::TrialConfig& config) {
          host().check_target(config.robot);
          setup.model = load_model(config, model_file);
        });
  } catch (const InvalidArgument& e) {
    const std::string& field = e.field();
    if (field == "condition" || field == "minutes" || field == "model") throw UsageError("--" + std::string(e.what()));
    if (field.rfind("options.", 0) == 0) throw UsageError("--set " + field.substr(8) + ": " + e.reason());  // the host's: options.robot.NAME
    throw UsageError(e.what());
  }
  return setup;
}

/// Runs the trial; the report names the world as the host knows it (a world file's name).
explorer::TrialReport run_trial(explorer::HostedRun& run, explorer::TrialObserver* observer, recording::TrialRecording* recording = nullptr) {
  explorer::Trial& trial = run.trial();
  if (observer) trial.add_observer(observer);
  if (recording) run.add_view(*recording);
  const StoppedBySignals stoppable(trial);
  return trial.run();
}

explorer::TrialReport run_trial(const TrialSetup& setup, explorer::TrialObserver* observer) {
  explorer::HostedRun run(host(), setup.config, setup.model);
  return run_trial(run, observer);
}

/// Refuses an output directory that cannot be written before any work is done.
void check_writable(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path probe = dir / ".vemx-write-test";
  std::FILE* f = ec ? nullptr : std::fopen(probe.c_str(), "w");
  if (!f) throw UsageError("--out: cannot write to '" + dir.string() + "'");
  std::fclose(f);
  fs::remove(probe);
}

int cmd_run(const std::string& world, const std::string& condition, std::uint64_t seed, double minutes, bool return_to_start, const fs::path& out,
            const std::string& model, const std::vector<std::string>& settings, fs::path record_file) {
  TrialSetup setup = make_setup(world, condition, seed, minutes, return_to_start, model, settings);
  if (!record_file.empty()) setup.config.record = true;
  if (setup.config.record && record_file.empty()) record_file = out / "recording.mcap";  // --set record=true
  explorer::HostedRun run(host(), setup.config, setup.model);                            // a bad world is refused before anything is written
  check_writable(out);
  std::optional<recording::TrialRecording> recording;
  if (setup.config.record) {
    try {
      recording.emplace(record_file.string(), recording::recording_options(setup.config));
    } catch (const FailedPrecondition& e) {  // "record: cannot record: PATH: why"
      throw UsageError(std::string("--") + e.what());
    }
  }
  stop_on_signals();  // from here on a signal stops the trial and keeps what it did
  std::printf("vemx-explore: %s, condition %s, seed %llu, %.1f min of robot time\n", run.world().c_str(), condition.c_str(),
              static_cast<unsigned long long>(seed), minutes);
  ProgressPrinter progress;
  const explorer::TrialReport report = run_trial(run, &progress, recording ? &*recording : nullptr);
  explorer::write_report(report, out);
  if (recording) {
    const recording::RecordingSummary r = recording->finish();
    if (!r.error.empty()) throw std::runtime_error("--record: the recording stopped early: " + r.error);
    std::uint64_t messages = 0;
    for (const auto& [topic, n] : r.messages) messages += n;
    std::printf("recorded %s: %.1f MB, %llu messages on %zu topics\n", r.path.c_str(), double(r.bytes) / 1e6,
                static_cast<unsigned long long>(messages), r.messages.size());
  }
  const auto& s = report.summary;
  std::printf(
      "%s seed %llu: %.1f min, %d rooms explored (%d anomalous), coverage %.1f m2, path %.1f m, %u bumps, end %s, "
      "wall %.2f s (%.0fx real time); wrote %s and %s\n",
      s.condition.c_str(), static_cast<unsigned long long>(s.seed), s.sim_time_s / 60.0, s.rooms_explored, s.anomaly_rooms_explored, s.coverage_m2,
      s.path_length_m, s.bumps, s.end_reason.c_str(), s.wall_time_s, s.sim_time_s / std::max(1e-9, s.wall_time_s), (out / "report.json").c_str(),
      (out / "map.png").c_str());
  if (const int signo = g_signal.load(); signo != 0) {
    std::fprintf(stderr, "vemx-explore: stopped by %s; the partial report and map are written\n", signo == SIGINT ? "Ctrl-C (SIGINT)" : "SIGTERM");
    return 128 + signo;
  }
  return 0;
}

int cmd_bench(const std::string& world, std::uint64_t seed, bool json_only) {
  const TrialSetup setup = make_setup(world, "frontier", seed, 12.0);
  const explorer::TrialReport report = run_trial(setup, nullptr);

  // One replan on a whole-building map (the final map of a 40-minute trial, which has seen nearly every
  // room), as the exploration loop does it: costmap, Dijkstra from the robot, frontier search, and the path to
  // the best frontier read off the Dijkstra tree.
  const explorer::TrialReport long_trial = run_trial(make_setup(world, "frontier", seed, 40.0), nullptr);
  const robot::Pose2 pose = long_trial.path.back();
  const planner::OccupancyGrid& full = long_trial.final_map;
  // The benchmark map is 20 x 20 m; the building is larger, so it is also timed on a 20 x 20 m crop
  // centred on the hall.
  const double crop_m = 20.0;
  const int side = int(std::lround(crop_m / full.resolution_m));
  planner::OccupancyGrid crop(full.resolution_m, {-crop_m / 2, -crop_m / 2}, side, side);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const planner::Cell c = full.cell_at(crop.center({x, y}));
      if (full.contains(c)) crop.at({x, y}) = full.at(c);
    }
  const robot::Pose2 crop_pose{0.0, 0.0, 0.0};  // the hall's centre

  struct Split {
    double costmap = 0, dijkstra = 0, frontiers = 0, path = 0, total = 0;
    std::size_t found = 0;
  };
  auto time_replan = [&](const planner::OccupancyGrid& grid, const robot::Pose2& from) {
    using clock = std::chrono::steady_clock;
    auto ms_since = [](clock::time_point t) { return std::chrono::duration<double, std::milli>(clock::now() - t).count(); };
    const int repeats = 50;
    Split split;
    for (int i = 0; i < repeats; ++i) {
      auto t = clock::now();
      const planner::Costmap costmap(grid, setup.config.exploration.costmap);
      split.costmap += ms_since(t);
      t = clock::now();
      const planner::Cell cell = grid.cell_at({from.x_m, from.y_m});
      const auto field = planner::dijkstra(costmap, cell);
      split.dijkstra += ms_since(t);
      t = clock::now();
      const auto found = planner::find_frontiers(costmap, field, from, setup.config.exploration.frontier);
      split.frontiers += ms_since(t);
      split.found = found.size();
      t = clock::now();
      if (!found.empty()) planner::path_to(costmap, field, found.front().goal_cell);
      split.path += ms_since(t);
    }
    for (double* v : {&split.costmap, &split.dijkstra, &split.frontiers, &split.path}) *v /= repeats;
    split.total = split.costmap + split.dijkstra + split.frontiers + split.path;
    return split;
  };
  auto to_json = [&](const Split& s, const planner::OccupancyGrid& grid) {
    return nlohmann::json{{"ms", s.total},
                          {"split_ms", {{"costmap", s.costmap}, {"dijkstra", s.dijkstra}, {"frontiers", s.frontiers}, {"path", s.path}}},
                          {"map_m", {grid.width * grid.resolution_m, grid.height * grid.resolution_m}},
                          {"free_m2", grid.free_area_m2()},
                          {"frontiers", s.found}};
  };
  const Split on_crop = time_replan(crop, crop_pose), on_full = time_replan(full, pose);

  nlohmann::json result = {{"world", report.summary.world},
                           {"seed", seed},
                           {"trial_sim_s", report.summary.sim_time_s},
                           {"trial_wall_s", report.summary.wall_time_s},
                           {"real_time_factor", report.summary.sim_time_s / report.summary.wall_time_s},
                           {"end_reason", report.summary.end_reason},
                           {"replan_ms", on_crop.total},
                           {"replan_20m", to_json(on_crop, crop)},
                           {"replan_full_map", to_json(on_full, full)}};
  if (!json_only) {
    std::printf(
        "vemx-explore bench: 12-minute frontier trial in %.2f s (%.0fx real time); one replan (costmap + Dijkstra + "
        "frontier search + path) %.2f ms on a 20 x 20 m map, %.2f ms on the whole %.1f x %.1f m building\n",
        report.summary.wall_time_s, report.summary.sim_time_s / report.summary.wall_time_s, on_crop.total, on_full.total,
        full.width * full.resolution_m, full.height * full.resolution_m);
  }
  std::cout << result.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  CLI::App app{"vemx-explore: run one exploration trial on the simulated robot and write report.json and map.png"};
  std::string world = "eight_rooms", condition = "frontier", seed_text = "0", out;
  double minutes = 12.0;
  bool json_only = false, verbose = false, return_to_start = false;
  const auto non_negative_integer = CLI::Validator(
      [](std::string& s) { return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos ? "" : "must be a non-negative integer"; },
      "UINT");
  std::string shipped;
  for (const std::string& name : sim::shipped_world_names()) shipped += (shipped.empty() ? "" : ", ") + name;
  app.add_option("--world", world, "a shipped world (" + shipped + ") or a world file");
  app.add_option("--condition", condition, condition_names(", ", " or "));
  app.add_option("--seed", seed_text, "non-negative integer: start pose and sensor noise")->check(non_negative_integer);
  app.add_option("--minutes", minutes, "robot time (default 12, the paper's)");
  app.add_option("--out", out, "directory for report.json and map.png");
  app.add_flag("--return-to-start", return_to_start, "drive back to the start once everything is explored");
  std::string model;
  std::vector<std::string> settings;
  app.add_option("--model", model,
                 "checkpoint (its manifest FILE.json beside it) for " + condition_names(", ", ", ", true) + "; default: the shipped one");
  app.add_option("--set", settings, "override a trial setting, NAME=VALUE (e.g. curiosity.ssim_threshold=0.9)");
  std::string record_file;
  app.add_option("--record", record_file,
                 "record the trial as an MCAP file of ROS 2 topics (Foxglove, ros2 bag); --set record=true: OUT/recording.mcap");
  app.add_flag("--verbose", verbose, "log the planner's decisions (goals, blacklist, recoveries)");
  auto* bench = app.add_subcommand("bench", "time a 12-minute frontier trial and one replan on a whole-building map");
  bench->add_flag("--json", json_only, "print only the JSON object");

  return tool::run(
      "vemx-explore", app, argc, argv,
      [&] {
    if (verbose) spdlog::set_level(spdlog::level::debug);
    std::uint64_t seed = 0;
    if (std::from_chars(seed_text.data(), seed_text.data() + seed_text.size(), seed).ec != std::errc())
      throw UsageError("--seed: '" + seed_text + "' is out of range");
    if (bench->parsed()) return cmd_bench(world, seed, json_only);
    if (out.empty()) throw UsageError("--out: required (the directory for report.json and map.png)");
    return cmd_run(world, condition, seed, minutes, return_to_start, out, model, settings, record_file);
      },
      {tool::exit_rule<sim::WorldError>(tool::kExitUsage)});
}
