// vemx: the command line of vemx-server (see `vemx --help` for the exit codes).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>

#include <sys/wait.h>
#include <csignal>

#include "vemx/client/client.hpp"
#include "vemx/common/atomic_file.hpp"
#include "vemx/common/conditions.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/common/token_file.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/experiment/experiment.hpp"
#include "vemx/experiment/slurm.hpp"

using namespace vemx;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kOk = tool::kExitOk, kRefused = tool::kExitFailure, kUsage = tool::kExitUsage, kConnection = 3;
using tool::UsageError;

struct Options {
  std::string server = "127.0.0.1:7878";
  std::string token_file;
  client::Tls tls;
  bool json_output = false;
};

std::string read_token(const std::string& file) {
  if (file.empty()) return "";
  std::optional<std::string> token = read_token_file(file);
  if (!token) throw UsageError("--token-file: cannot read '" + file + "'");
  return *token;
}

std::unique_ptr<client::Client> connect(const Options& o) {
  client::Endpoint endpoint;
  try {
    endpoint = client::parse_endpoint(o.server);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--server: ") + e.what());
  }
  client::Tls tls = o.tls;
  tls.enabled = tls.enabled || !tls.ca_file.empty();  // --ca says TLS
  return client::Client::connect(endpoint, read_token(o.token_file), client::Client::Timeout(10000), tls);
}

std::string read_file(const std::string& path, const char* option) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(std::string(option) + ": cannot read '" + path + "'");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_file(const fs::path& path, const std::string& data, const char* option) {
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  try {
    write_file_atomically(path, data);
  } catch (const std::runtime_error&) {
    throw UsageError(std::string(option) + ": cannot write '" + path.string() + "'");
  }
}

json trial_json(const wire::TrialInfo& t) {
  return {{"trial_id", t.trial_id()},
          {"state", t.state()},
          {"world", t.world()},
          {"condition", t.condition()},
          {"seed", t.seed()},
          {"minutes", t.minutes()},
          {"model", t.model()},
          {"memory", t.memory()},
          {"created_utc", t.created_utc()},
          {"sim_time_s", t.sim_time_s()},
          {"rooms_explored", t.rooms_explored()},
          {"anomaly_rooms_explored", t.anomaly_rooms_explored()},
          {"end_reason", t.end_reason()},
          {"error", t.error()},
          {"robot", t.robot()},
          {"recorded", t.recorded()},
          {"recording_bytes", t.recording_bytes()}};
}

json model_json(const wire::ModelInfo& m) {
  json j = {{"id", m.id()},
            {"architecture", m.architecture()},
            {"tags", std::vector<std::string>(m.tags().begin(), m.tags().end())},
            {"input_size", m.input_size()},
            {"training_world", m.training_world()},
            {"steps", m.steps()},
            {"created_utc", m.created_utc()}};
  j["final_ssim"] = std::isnan(m.final_ssim()) ? json(nullptr) : json(m.final_ssim());
  return j;
}

/// Prints `items` as one JSON array, each item as `to_json` writes it.
template <typename Items, typename ToJson>
int print_json_array(const Items& items, ToJson to_json) {
  json list = json::array();
  for (const auto& item : items) list.push_back(to_json(item));
  std::cout << list.dump() << "\n";
  return kOk;
}

// ---- status ----

int cmd_status(const Options& o) {
  const auto c = connect(o);
  const wire::Status s = c->status();
  if (o.json_output) {
    json models = json::array();
    for (const auto& m : s.models()) models.push_back(model_json(m));
    std::cout << json{{"server_version", s.server_version()},
                      {"uptime_s", s.uptime_s()},
                      {"trials_running", s.trials_running()},
                      {"trials_queued", s.trials_queued()},
                      {"trials_ended", s.trials_ended()},
                      {"workers", s.workers()},
                      {"queue_capacity", s.queue_capacity()},
                      {"connections", s.connections()},
                      {"subscriptions", s.subscriptions()},
                      {"load", s.load()},
                      {"models", models},
                      {"worlds", std::vector<std::string>(s.worlds().begin(), s.worlds().end())}}
                     .dump()
              << "\n";
    return kOk;
  }
  std::printf(
      "vemx-server %s, up %.0f s\n  trials: %u running, %u queued (capacity %u), %u ended; %u workers, load %.2f\n"
      "  connections %u, subscriptions %u\n  models:\n",
      s.server_version().c_str(), s.uptime_s(), s.trials_running(), s.trials_queued(), s.queue_capacity(), s.trials_ended(), s.workers(), s.load(),
      s.connections(), s.subscriptions());
  for (const auto& m : s.models()) {
    std::string tags;
    for (const auto& t : m.tags()) tags += (tags.empty() ? "" : ", ") + t;
    std::printf("    %.12s  %-8s %s\n", m.id().c_str(), m.architecture().c_str(), tags.c_str());
  }
  return kOk;
}

// ---- trials ----

/// What `watch` shows: a progress bar of robot time, an SSIM sparkline, and room entries as they happen.
class Watcher {
 public:
  Watcher(std::string trial_id, double minutes, bool json_output)
      : trial_id_(std::move(trial_id)), duration_s_(minutes * 60.0), json_(json_output), tty_(isatty(STDOUT_FILENO)) {}

  void on_event(const wire::TrialEvent& e) {
    if (e.trial_id() != trial_id_) return;
    std::lock_guard lock(mutex_);
    t_s_ = e.t_s();
    if (json_) print_json(e);
    switch (e.body_case()) {
      case wire::TrialEvent::kSsim:
        ssim_.push_back(e.ssim().ssim());
        if (ssim_.size() > 40) ssim_.erase(ssim_.begin());
        break;
      case wire::TrialEvent::kRoom:
        if (e.room().what() == wire::RoomChange::ENTERED || e.room().what() == wire::RoomChange::EXPLORED) {
          const bool explored = e.room().what() == wire::RoomChange::EXPLORED;
          if (explored) {
            ++rooms_;
            anomalous_ += e.room().anomalous();
          }
          // The SSIM beside each room line: on entering, the sparkline is what the camera saw on the way in.
          if (!json_) line(std::string(explored ? "explored " : "entered  ") + e.room().room_id() + " (" + e.room().kind() + ")" + ssim_text());
        }
        break;
      case wire::TrialEvent::kEnd:
        ended_ = true;
        reason_ = e.end().reason();
        state_ = e.end().state();
        if (!json_) {
          line(status_text());
          line("ended: " + reason_ + (reason_ == state_ ? "" : " (" + state_ + ")"));
        }
        cv_.notify_all();
        return;
      default:
        break;
    }
    if (!json_ && tty_)
      redraw();
    else if (!json_ && t_s_ >= next_plain_s_) {
      next_plain_s_ = t_s_ + 30.0;
      line(status_text());
    }
  }

  /// Waits for the end event; returns the final state. Throws ConnectionError when the connection is lost
  /// before it.
  std::string wait() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return ended_ || lost_; });
    if (!ended_) {
      if (tty_ && !json_) std::printf("\n");
      throw client::ConnectionError("connection lost while watching trial " + trial_id_ + ": " + why_lost_);
    }
    return state_;
  }
  void connection_lost(const std::string& why) {
    std::lock_guard lock(mutex_);
    lost_ = true;
    why_lost_ = why;
    cv_.notify_all();
  }
  void end_without_event(const std::string& state) {
    std::lock_guard lock(mutex_);
    ended_ = true;
    state_ = state;
    cv_.notify_all();
  }

 private:
  std::string sparkline() const {
    static const char* bars[] = {"\u2581", "\u2582", "\u2583", "\u2584", "\u2585", "\u2586", "\u2587", "\u2588"};
    std::string s;
    for (double v : ssim_) s += bars[std::clamp(int(std::lround((std::clamp(v, 0.6, 1.0) - 0.6) * 17.5)), 0, 7)];  // 0.6 .. 1
    return s;
  }
  std::string status_text() const {
    const int width = 24;
    const int filled = duration_s_ > 0 ? std::clamp(int(width * t_s_ / duration_s_), 0, width) : 0;
    char head[160];
    std::snprintf(head, sizeof head, "[%s%s] %6.1f / %.0f s  rooms %d (%d anomalous)", std::string(std::size_t(filled), '#').c_str(),
                  std::string(std::size_t(width - filled), '.').c_str(), t_s_, duration_s_, rooms_, anomalous_);
    return head + ssim_text();
  }
  /// "  ssim 0.912 " and a sparkline of the latest 40 clips; empty before the first (and for frontier).
  std::string ssim_text() const {
    if (ssim_.empty()) return "";
    char text[32];
    std::snprintf(text, sizeof text, "  ssim %.3f ", ssim_.back());
    return text + sparkline();
  }
  void line(const std::string& text) {
    if (tty_) std::printf("\r\033[K");
    std::printf("%8.1f s  %s\n", t_s_, text.c_str());
    std::fflush(stdout);
  }
  void redraw() {
    std::printf("\r\033[K%s", status_text().c_str());
    std::fflush(stdout);
  }
  void print_json(const wire::TrialEvent& e) {
    json j = {{"trial_id", e.trial_id()}, {"tick", e.tick()}, {"t_s", e.t_s()}, {"dropped", e.dropped()}};
    switch (e.body_case()) {
      case wire::TrialEvent::kSsim:
        j["ssim"] = e.ssim().ssim();
        break;
      case wire::TrialEvent::kPose:
        j["pose"] = {e.pose().x(), e.pose().y(), e.pose().yaw()};
        break;
      case wire::TrialEvent::kRoom:
        j["room"] = {{"what", wire::RoomChange::What_Name(e.room().what())}, {"id", e.room().room_id()}, {"kind", e.room().kind()}};
        break;
      case wire::TrialEvent::kGoal:
        j["goal"] = {e.goal().x(), e.goal().y()};
        break;
      case wire::TrialEvent::kCoverage:
        j["coverage_m2"] = e.coverage().coverage_m2();
        break;
      case wire::TrialEvent::kBumps:
        j["bumps"] = e.bumps().bumps();
        break;
      case wire::TrialEvent::kEnd:
        j["end"] = {{"reason", e.end().reason()}, {"state", e.end().state()}};
        break;
      default:
        return;
    }
    std::cout << j.dump() << "\n" << std::flush;
  }

  const std::string trial_id_;
  const double duration_s_;
  const bool json_, tty_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<double> ssim_;
  double t_s_ = 0.0, next_plain_s_ = 30.0;  // without a terminal: a status line every 30 s of robot time
  int rooms_ = 0, anomalous_ = 0;
  bool ended_ = false, lost_ = false;
  std::string reason_, state_, why_lost_;
};

std::optional<wire::TrialInfo> find_trial(client::Client& c, const std::string& id) {
  for (const auto& t : c.list_trials(100000))
    if (t.trial_id() == id) return t;
  return std::nullopt;
}

/// Why a trial failed, as the server recorded it ("robot: nothing heard on /scan ..."); empty when it did not
/// fail or the server gave no reason.
std::string failure_of(client::Client& c, const std::string& id) {
  const auto info = find_trial(c, id);
  return info && info->state() == "failed" ? info->error() : "";
}

/// The server's refusal of a report or map that a failed trial has not, with why the trial failed.
[[noreturn]] void rethrow_with_failure(client::Client& c, const std::string& id, const client::RemoteError& e) {
  if (e.code() == wire::FAILED_PRECONDITION)
    if (const std::string why = failure_of(c, id); !why.empty()) {
      const std::string message = e.what(), code = wire::ErrorCode_Name(e.code()) + ": ";
      throw client::RemoteError(e.code(), (message.rfind(code, 0) == 0 ? message.substr(code.size()) : message) + ": " + why);
    }
  throw e;
}

int watch(client::Client& c, const std::string& trial_id, const Options& o) {
  auto info = find_trial(c, trial_id);
  if (!info) throw client::RemoteError(wire::NOT_FOUND, "trial_id: no trial '" + trial_id + "'");
  Watcher watcher(trial_id, info->minutes(), o.json_output);
  // The handlers refer to the watcher: take them back however this function is left.
  struct Unhook {
    client::Client& c;
    ~Unhook() {
      c.on_event(nullptr);
      c.on_disconnect(nullptr);
    }
  } unhook{c};
  c.on_event([&](const wire::TrialEvent& e) { watcher.on_event(e); });
  c.on_disconnect([&](const std::string& why) { watcher.connection_lost(why); });
  c.subscribe(trial_id, {wire::SSIM, wire::EVENTS});
  // It may have ended before the subscription: then no end event comes.
  info = find_trial(c, trial_id);
  if (info && info->state() != "queued" && info->state() != "running") watcher.end_without_event(info->state());
  const std::string state = watcher.wait();
  const std::string why = state == "failed" ? failure_of(c, trial_id) : "";
  if (!o.json_output) std::printf("trial %s: %s%s\n", trial_id.c_str(), state.c_str(), why.empty() ? "" : (": " + why).c_str());
  return state == "failed" ? kRefused : kOk;
}

/// Whether the server's refusal of a StartTrial is of one of its settings (`options`, what --set gave): the
/// field it names, with or without the request's "options." before it, is one of them; or of a field an
/// option of the command line gave (--minutes). That is a usage error, said as the user wrote it: "--set
/// NAME: reason", "--minutes: reason" (the wire's "options." is the protocol's, not the user's).
template <class Settings>
std::optional<std::string> setting_refusal(const client::RemoteError& e, const Settings& options) {
  if (e.code() != wire::INVALID_ARGUMENT) return std::nullopt;
  std::string message = e.what();
  const std::string code = wire::ErrorCode_Name(e.code()) + ": ";
  if (message.rfind(code, 0) == 0) message.erase(0, code.size());
  for (const char* prefix : {"start_trial.options.", "options."})
    if (message.rfind(prefix, 0) == 0) message.erase(0, std::string(prefix).size());
  for (const auto& [name, value] : options)
    if (message.rfind(name + ":", 0) == 0 || message.rfind(name + " ", 0) == 0) return "--set " + message;
  // A request field the command line's own option gave: "minutes: must be in (0, 1440]" is --minutes's.
  for (const char* field : {"minutes", "seed", "world", "condition", "model", "robot", "domain", "namespace", "rooms", "memory"})
    if (message.rfind(std::string(field) + ":", 0) == 0) return "--" + message;
  return std::nullopt;
}

/// Starts a trial; a refusal of its settings becomes a usage error (exit 2), as vemx-explore gives for them.
wire::TrialStarted start_checked(client::Client& c, const wire::StartTrial& start) {
  try {
    return c.start_trial(start);
  } catch (const client::RemoteError& e) {
    if (const auto refusal = setting_refusal(e, start.options())) throw UsageError(*refusal);
    throw;
  }
}

int cmd_trial_start(const Options& o, const wire::StartTrial& start, bool watch_it) {
  const auto c = connect(o);
  const wire::TrialStarted started = start_checked(*c, start);
  if (o.json_output && !watch_it)
    std::cout << json{{"trial_id", started.trial_id()}, {"queue_position", started.queue_position()}}.dump() << "\n";
  else if (!o.json_output)
    std::printf("trial %s started%s\n", started.trial_id().c_str(), started.queue_position() ? " (queued)" : "");
  return watch_it ? watch(*c, started.trial_id(), o) : kOk;
}

int cmd_trial_list(const Options& o, std::uint32_t limit) {
  const auto c = connect(o);
  const auto trials = c->list_trials(limit);
  if (o.json_output) return print_json_array(trials, trial_json);
  std::printf("%-9s %-11s %-18s %-15s %6s %7s %7s %-9s %-9s %-9s %s\n", "trial", "state", "world", "condition", "seed", "minutes", "rooms",
              "anomalous", "robot", "recording", "memory");
  for (const auto& t : trials) {
    char recording[32] = "-";
    if (t.recorded()) std::snprintf(recording, sizeof recording, "%.1f MB", double(t.recording_bytes()) / 1e6);
    std::printf("%-9s %-11s %-18s %-15s %6llu %7.1f %7u %-9u %-9s %-9s %s\n", t.trial_id().c_str(), t.state().c_str(), t.world().c_str(),
                t.condition().c_str(), static_cast<unsigned long long>(t.seed()), t.minutes(), t.rooms_explored(), t.anomaly_rooms_explored(),
                t.robot().c_str(), recording, t.memory().empty() ? "-" : t.memory().c_str());
    if (!t.error().empty()) std::printf("%-9s %s: %s\n", "", t.state().c_str(), t.error().c_str());  // why it failed (or was cut short)
  }
  return kOk;
}

int cmd_trial_stop(const Options& o, const std::string& id) {
  const auto c = connect(o);
  const auto stopping = c->stop_trial(id);
  if (o.json_output)
    std::cout << json{{"trial_id", stopping.trial_id()}, {"state", stopping.state()}}.dump() << "\n";
  else
    std::printf("trial %s: %s\n", id.c_str(), stopping.state() == "running" ? "stopping at its next tick" : stopping.state().c_str());
  return kOk;
}

// ---- reports ----

int cmd_report(const Options& o, const std::string& id, bool as_json, bool as_csv, const std::string& png_dir, const std::string& mcap_file) {
  const auto c = connect(o);
  // A recording is some megabytes: it may take longer than a report.
  client::ReportFiles r;
  try {
    r = c->get_report(id, true, client::Client::Timeout(mcap_file.empty() ? 120000 : 600000), !mcap_file.empty());
  } catch (const client::RemoteError& e) {
    rethrow_with_failure(*c, id, e);
  }
  if (!mcap_file.empty()) {
    write_file(mcap_file, r.files.at("recording.mcap"), "--mcap");
    if (!as_json && !as_csv && !o.json_output)
      std::printf("wrote %s (%.1f MB)\n", mcap_file.c_str(), double(r.files.at("recording.mcap").size()) / 1e6);
  }
  if (!r.files.count("report.json")) {  // a trial a crash cut short has no report, only the recording the server kept (PROTOCOL.md §7)
    std::fprintf(stderr, "vemx: trial %s has no report (%s: %s); only its recording was written\n", id.c_str(), r.header.trial().state().c_str(),
                 r.header.trial().error().c_str());
    return png_dir.empty() && !as_json && !as_csv && !o.json_output ? kOk : kRefused;
  }
  const std::string& text = r.files.at("report.json");
  if (!png_dir.empty()) {
    write_file(fs::path(png_dir) / "map.png", r.files.at("map.png"), "--png");
    write_file(fs::path(png_dir) / "report.json", text, "--png");
    for (const char* nav2 : {"map.pgm", "map.yaml"})  // the final map as Nav2's map_saver writes it, where the trial had one
      if (r.files.count(nav2)) write_file(fs::path(png_dir) / nav2, r.files.at(nav2), "--png");
  }
  if (as_json || o.json_output) {
    std::cout << text;
    return kOk;
  }
  const json report = json::parse(text);
  if (as_csv) {
    std::printf("t_s,x,y,yaw,coverage_m2,room,ssim\n");
    for (const auto& s : report.at("time_series")) {
      std::printf("%g,%g,%g,%g,%g,%s,%s\n", s.value("t_s", 0.0), s.value("x", 0.0), s.value("y", 0.0), s.value("yaw", 0.0),
                  s.value("coverage_m2", 0.0), s.contains("room") && s["room"].is_string() ? s["room"].get<std::string>().c_str() : "",
                  s.contains("ssim") && s["ssim"].is_number() ? std::to_string(s["ssim"].get<double>()).c_str() : "");
    }
    return kOk;
  }
  const auto& h = r.header;
  std::printf(
      "trial %s: %s, %s, seed %llu, %s\n  %.1f min of robot time in %.1f s, path %.1f m, coverage %.1f m2, %u bumps\n"
      "  rooms explored: %u (%u anomalous)\n",
      id.c_str(), h.trial().world().c_str(), h.trial().condition().c_str(), static_cast<unsigned long long>(h.trial().seed()),
      h.trial().end_reason().c_str(), h.sim_time_s() / 60.0, h.wall_time_s(), h.path_length_m(), h.coverage_m2(), h.bumps(),
      h.trial().rooms_explored(), h.trial().anomaly_rooms_explored());
  for (const auto& room : h.rooms())
    std::printf("    %-12s %-16s entered %6.1f s%s\n", room.id().c_str(), room.kind().c_str(), room.entered_s(),
                room.explored() ? ("  explored " + std::to_string(int(room.explored_s())) + " s").c_str() : "");
  if (!png_dir.empty())
    std::printf("  wrote %s%s\n", (fs::path(png_dir) / "map.png").c_str(),
                r.files.count("map.pgm") ? " and map.pgm + map.yaml (Nav2's map_server)" : "");
  return kOk;
}

int cmd_map(const Options& o, const std::string& id, const std::string& png) {
  const auto c = connect(o);
  client::ReportFiles r;
  try {
    r = c->get_report(id, true);
  } catch (const client::RemoteError& e) {
    rethrow_with_failure(*c, id, e);
  }
  write_file(png, r.files.at("map.png"), "--png");
  if (!o.json_output) std::printf("wrote %s\n", png.c_str());
  return kOk;
}

// ---- models ----

int print_model(const Options& o, const wire::ModelInfo& m, const char* verb) {
  if (o.json_output)
    std::cout << model_json(m).dump() << "\n";
  else
    std::printf("%s %s (%s)\n", verb, m.id().c_str(), m.architecture().c_str());
  return kOk;
}

int cmd_model_list(const Options& o) {
  const auto c = connect(o);
  const auto models = c->list_models();
  if (o.json_output) return print_json_array(models, model_json);
  std::printf("%-14s %-9s %6s %8s %s\n", "id", "arch", "steps", "ssim", "tags");
  for (const auto& m : models) {
    std::string tags;
    for (const auto& t : m.tags()) tags += (tags.empty() ? "" : ", ") + t;
    std::printf("%.12s   %-9s %6lld %8.4f %s\n", m.id().c_str(), m.architecture().c_str(), static_cast<long long>(m.steps()), m.final_ssim(),
                tags.c_str());
  }
  return kOk;
}

// ---- memories ----

json memory_json(const wire::MemoryInfo& m) {
  return {{"name", m.name()},
          {"architecture", m.architecture()},
          {"created_utc", m.created_utc()},
          {"version", m.current().version()},
          {"model_id", m.current().model_id()},
          {"clips_learned", m.current().clips_learned()},
          {"held_out_ssim", m.current().has_held_out_ssim() ? json(m.current().held_out_ssim()) : json(nullptr)},
          {"learning_trial", m.learning_trial()},
          {"inference_trials", std::vector<std::string>(m.inference_trials().begin(), m.inference_trials().end())}};
}

std::string ssim_text(const wire::MemoryVersion& v) {
  if (!v.has_held_out_ssim()) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.4f", v.held_out_ssim());
  return text;
}

int print_memory(const Options& o, const wire::MemoryInfo& m) {
  if (o.json_output)
    std::cout << memory_json(m).dump() << "\n";
  else
    std::printf("memory %s (%s): version %u, model %.12s, held-out SSIM %s\n", m.name().c_str(), m.architecture().c_str(), m.current().version(),
                m.current().model_id().c_str(), ssim_text(m.current()).c_str());
  return kOk;
}

int print_version(const Options& o, const wire::MemoryVersion& v, const std::string& verb) {
  if (o.json_output)
    std::cout << client::to_json(v).dump() << "\n";
  else
    std::printf("%s: memory %s version %u, model %.12s, held-out SSIM %s\n", verb.c_str(), v.memory().c_str(), v.version(), v.model_id().c_str(),
                ssim_text(v).c_str());
  return kOk;
}

int cmd_memory_list(const Options& o) {
  const auto c = connect(o);
  const auto memories = c->list_memories();
  if (o.json_output) return print_json_array(memories, memory_json);
  std::printf("%-20s %-9s %7s %-14s %9s %8s %s\n", "name", "arch", "version", "model", "clips", "held-out", "trials");
  for (const auto& m : memories) {
    std::string trials = m.learning_trial().empty() ? "" : m.learning_trial() + " (learning)";
    for (const auto& t : m.inference_trials()) trials += (trials.empty() ? "" : ", ") + t;
    std::printf("%-20s %-9s %7u %.12s   %9llu %8s %s\n", m.name().c_str(), m.architecture().c_str(), m.current().version(),
                m.current().model_id().c_str(), static_cast<unsigned long long>(m.current().clips_learned()), ssim_text(m.current()).c_str(),
                trials.empty() ? "-" : trials.c_str());
  }
  return kOk;
}

int cmd_memory_history(const Options& o, const std::string& name) {
  const auto c = connect(o);
  const wire::MemoryHistory h = c->memory_history(name);
  if (o.json_output) {
    json list = json::array();
    for (const auto& v : h.versions()) list.push_back(client::to_json(v));
    std::cout << json{{"name", h.name()}, {"versions", list}}.dump() << "\n";
    return kOk;
  }
  std::printf("%7s %-14s %-14s %-8s %-8s %7s %9s %8s %s\n", "version", "model", "parent", "reason", "trial", "steps", "clips", "held-out", "created");
  for (const auto& v : h.versions())
    std::printf("%7u %.12s   %-14.12s %-8s %-8s %7llu %9llu %8s %s\n", v.version(), v.model_id().c_str(),
                v.parent_model_id().empty() ? "-" : v.parent_model_id().c_str(), v.reason().c_str(),
                v.trial_id().empty() ? "-" : v.trial_id().c_str(), static_cast<unsigned long long>(v.steps()),
                static_cast<unsigned long long>(v.clips_learned()), ssim_text(v).c_str(), v.created_utc().c_str());
  return kOk;
}

int cmd_model_upload(const Options& o, const std::string& file, const std::string& tag) {
  const std::string weights = read_file(file, "FILE");
  const std::string manifest = read_file(file + ".json", "FILE.json (the manifest beside the checkpoint)");
  const auto c = connect(o);
  try {
    return print_model(o, c->upload_model(weights, manifest, tag), "stored");
  } catch (const std::invalid_argument& e) {
    throw UsageError(file + ".json: " + e.what());
  }
}

int cmd_model_download(const Options& o, const std::string& model, const std::string& file) {
  const auto c = connect(o);
  const auto [info, weights] = c->download_model(model);
  write_file(file, weights, "FILE");
  write_file(file + ".json", json::parse(info.manifest_json()).dump(2) + "\n", "FILE");
  return print_model(o, info, ("wrote " + file + ":").c_str());
}

// ---- experiment ----

std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted = true; }

/// A vemx program installed beside vemx (or, in a build tree, in its folder there); empty when there is none.
fs::path sibling_binary(const std::string& name, const std::string& build_folder) {
  const fs::path self = fs::read_symlink("/proc/self/exe").parent_path();
  for (const fs::path& candidate : {self / name, self.parent_path() / build_folder / name})
    if (fs::exists(candidate)) return candidate;
  return {};
}

/// A vemx-server of our own on a free loopback port, stopped (SIGTERM) when this goes out of scope.
class OwnServer {
 public:
  OwnServer(const fs::path& data, int workers) {
    binary_ = sibling_binary("vemx-server", "server");
    if (binary_.empty()) throw UsageError("experiment: no vemx-server beside vemx to start (give --server HOST:PORT)");
    fs::create_directories(data);
    log_ = data / "server.log";
    fs::remove(log_);  // an earlier run's log names an earlier port
    pid_ = ::fork();
    if (pid_ == 0) {
      std::freopen(log_.c_str(), "w", stderr);
      std::freopen(log_.c_str(), "a", stdout);
      const std::string data_arg = data.string(), workers_arg = std::to_string(workers);
      ::execl(binary_.c_str(), binary_.c_str(), "--listen", "127.0.0.1:0", "--data", data_arg.c_str(), "--workers", workers_arg.c_str(),
              static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    for (int i = 0; i < 400 && port_.empty(); ++i) {
      std::ifstream in(log_);
      for (std::string line; std::getline(in, line);)
        if (const auto at = line.find("listening on 127.0.0.1:"); at != std::string::npos)
          port_ = line.substr(at + 23, line.find(' ', at + 23) - at - 23);
      int status = 0;
      if (port_.empty() && ::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        throw UsageError("experiment: vemx-server did not start (see " + log_.string() + ")");
      }
      if (port_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    if (port_.empty()) throw UsageError("experiment: vemx-server did not start (see " + log_.string() + ")");
  }
  ~OwnServer() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  std::string address() const { return "127.0.0.1:" + port_; }

 private:
  fs::path binary_, log_;
  pid_t pid_ = -1;
  std::string port_;
};

struct ExperimentArgs {
  std::string conditions = condition_names(",", ",");
  int trials = 10;
  std::string seeds;
  double minutes = 12.0;
  std::string world = "eight_rooms";
  int parallel = 2;
  std::vector<std::string> settings;
  std::string out;
  std::string memory;
  bool trials_given = false;
  std::string backend = "server";
  experiment::SlurmOptions slurm;
  std::string collect;
};

/// Before a Slurm submission: the plan's world and settings as vemx-explore, which each task runs, takes them,
/// tried on a trial of 0.02 minutes here (1.2 s of robot time: a tick at any tick_hz), so that a typo is a
/// usage error now and not a failure of every task on the cluster. Its refusal (exit 2) becomes ours.
void check_on_explore(const fs::path& explore, const experiment::ExperimentPlan& plan) {
  char pattern[] = "/tmp/vemx-check-XXXXXX";
  if (!::mkdtemp(pattern)) return;  // no scratch folder: the tasks will tell
  const fs::path scratch = pattern, log = scratch / "explore.log";
  std::vector<std::string> args = {
      explore.string(), "--world", plan.world, "--condition", "frontier", "--seed", "0", "--minutes", "0.02", "--out", (scratch / "trial").string()};
  for (const auto& [name, value] : plan.options) args.insert(args.end(), {"--set", name + "=" + value});
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(log.c_str(), "w", stderr);
    std::freopen("/dev/null", "w", stdout);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  int status = 0;
  if (pid > 0) ::waitpid(pid, &status, 0);
  std::ifstream in(log);
  std::string first;
  std::getline(in, first);
  in.close();
  std::error_code ec;
  fs::remove_all(scratch, ec);
  if (pid > 0 && WIFEXITED(status) && WEXITSTATUS(status) == tool::kExitUsage) {
    if (first.rfind("vemx-explore: ", 0) == 0) first.erase(0, 14);
    throw UsageError("vemx-explore, which each Slurm task runs, refuses this plan: " + first);
  }
}

/// The progress bar: redrawn in place on a terminal, a line per finished trial otherwise.
std::function<void(const experiment::Progress&)> progress_printer() {
  const bool tty = isatty(STDOUT_FILENO);
  auto last_done = std::make_shared<std::size_t>(std::size_t(-1));
  return [tty, last_done](const experiment::Progress& p) {
    const int width = 30, filled = p.total ? int(width * p.done / p.total) : 0;
    char line[256];
    std::snprintf(line, sizeof line, "[%s%s] %zu/%zu trials  %4.0f s", std::string(std::size_t(filled), '#').c_str(),
                  std::string(std::size_t(width - filled), '.').c_str(), p.done, p.total, p.elapsed_s);
    std::string running;
    for (const auto& r : p.running) running += (running.empty() ? "  running: " : ", ") + r;
    if (tty)
      std::printf("\r\033[K%s%s", line, running.c_str());
    else if (p.done != *last_done)
      std::printf("%s%s\n", line, running.c_str());
    *last_done = p.done;
    std::fflush(stdout);
  };
}

/// The summary, its files and what the terminal shows of them.
int finish_experiment(const Options& o, const experiment::ExperimentPlan& plan, const std::vector<experiment::TrialResult>& results,
                      const std::vector<wire::MemoryVersion>& versions, const std::vector<std::string>& missing = {}) {
  const auto summary = experiment::summarize(plan, results, versions, missing);
  const auto files = experiment::write_outputs(plan, results, summary);
  if (o.json_output) {
    std::cout << summary.dump() << "\n";
    return kOk;
  }
  // The results; the checkpoints and the long table of settings stay in the file.
  std::ifstream md(plan.out / "summary.md");
  for (std::string line; std::getline(md, line) && line != "## Checkpoints";) std::cout << line << "\n";
  std::printf("(checkpoints and every effective setting: summary.md)\n\nwrote");
  for (const auto& f : files) std::printf(" %s", f.filename().c_str());
  std::printf(" and %zu reports to %s\n", results.size(), plan.out.c_str());
  return kOk;
}

/// --collect DIR: the summary of whatever reports DIR holds, naming the trials of its plan that have none.
int cmd_experiment_collect(const Options& o, const fs::path& dir) {
  experiment::ExperimentPlan plan;
  try {
    plan = experiment::read_plan(dir);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--collect: ") + e.what());
  }
  const experiment::Collected collected = experiment::collect_reports(plan);
  const std::size_t total = plan.conditions.size() * plan.seeds.size();
  if (collected.results.empty())
    throw UsageError("--collect: " + dir.string() + " has none of its " + std::to_string(total) + " trials' reports yet");
  if (!collected.missing.empty()) {
    std::string names;
    for (const auto& m : collected.missing) names += (names.empty() ? "" : ", ") + m;
    std::fprintf(stderr, "vemx: %zu of %zu trials have no report yet (the summary leaves them out and lists them as missing): %s\n",
                 collected.missing.size(), total, names.c_str());
  }
  return finish_experiment(o, plan, collected.results, {}, collected.missing);
}

int cmd_experiment(Options o, const ExperimentArgs& a, bool server_named) {
  // Said before any trial runs, not after hours of them.
  if (const auto why = experiment::figures_unavailable()) std::fprintf(stderr, "vemx experiment: %s\n", why->c_str());
  if (!a.collect.empty()) return cmd_experiment_collect(o, a.collect);
  if (a.out.empty()) throw UsageError("--out: required (the experiment's folder), or --collect DIR");
  experiment::ExperimentPlan plan;
  try {
    plan.conditions = experiment::parse_conditions(a.conditions);
    if (a.trials < 1) throw std::invalid_argument("--trials: must be at least 1");
    plan.seeds = experiment::parse_seeds(a.seeds.empty() ? "1-" + std::to_string(a.trials) : a.seeds);
    if (!a.seeds.empty() && a.trials_given && int(plan.seeds.size()) != a.trials)
      throw std::invalid_argument("--trials: " + std::to_string(a.trials) + ", but --seeds names " + std::to_string(plan.seeds.size()));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (!(a.minutes > 0)) throw UsageError("--minutes: must be positive");
  if (a.parallel < 1 || a.parallel > 64) throw UsageError("--parallel: must be in [1, 64]");
  for (const auto& s : a.settings) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--set: '" + s + "' is not NAME=VALUE");
    plan.options[s.substr(0, eq)] = s.substr(eq + 1);
  }
  plan.minutes = a.minutes;
  plan.world = a.world;
  plan.memory = a.memory;
  plan.out = a.out;
  plan.backend = a.backend;
  // Resuming reuses the reports OUT holds: never under settings they did not run with.
  std::vector<experiment::SettingChange> changes;
  try {
    changes = experiment::resume_changes(plan);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
  if (!changes.empty()) {
    std::string list;
    for (const auto& c : changes) list += "\n  " + c.setting + ": " + c.earlier + " then, " + c.now + " now";
    throw UsageError("--out: " + plan.out.string() + " holds trials run with other settings than these, and resuming would label their results " +
                     "with these:" + list + "\nGive another --out for a new experiment, or the earlier settings to resume this one.");
  }
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const bool tty = isatty(STDOUT_FILENO);
  const std::size_t total = plan.conditions.size() * plan.seeds.size();

  if (a.backend == "slurm") {
    if (server_named) throw UsageError("--server: the slurm backend runs its trials on Slurm's nodes, not on a server");
    if (a.slurm.array_limit < 0) throw UsageError("--array-limit: must be 0 (no limit) or more");
    if (sibling_binary("vemx-explore", "explorer").empty())
      throw UsageError("--backend slurm: no vemx-explore beside vemx (each task runs it; the nodes need it at the same path)");
    check_on_explore(sibling_binary("vemx-explore", "explorer"), plan);
    experiment::SlurmOptions slurm = a.slurm;
    slurm.runner = fs::read_symlink("/proc/self/exe");
    experiment::SlurmRun run;
    try {
      run = experiment::run_on_slurm(plan, slurm, progress_printer(), [] { return g_interrupted.load(); });
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    } catch (const experiment::SlurmTasksFailed& e) {
      if (tty) std::printf("\n");
      std::fprintf(stderr, "vemx: %s\n(vemx experiment --collect %s summarizes the reports there are)\n", e.what(), plan.out.c_str());
      return kRefused;
    }
    if (tty) std::printf("\n");
    if (run.detached) {
      std::string jobs;
      for (auto id : run.job_ids) jobs += (jobs.empty() ? "" : " ") + std::to_string(id);
      std::fprintf(stderr,
                   "vemx: stopped following: %zu of %zu trials are done; job %s goes on running on the cluster. The same command again\n"
                   "follows it and resubmits what fails; scancel %s stops it.\n",
                   run.results.size(), total, jobs.c_str(), jobs.c_str());
      return kRefused;
    }
    return finish_experiment(o, plan, run.results, {});
  }
  if (a.backend != "server") throw UsageError("--backend: '" + a.backend + "' is not server or slurm");
  if (a.slurm.array_limit != 0 || !a.slurm.partition.empty() || !a.slurm.sbatch_args.empty())
    throw UsageError("--partition, --array-limit and --sbatch-arg are for --backend slurm");
  std::optional<OwnServer> own;
  if (!server_named) {
    own.emplace(plan.out / "server", a.parallel);
    o.server = own->address();
  }
  const auto c = connect(o);
  experiment::write_plan(plan);
  std::vector<experiment::TrialResult> results;
  try {
    results = experiment::run_experiment(*c, plan, a.parallel, progress_printer(), [] { return g_interrupted.load(); });
  } catch (const client::RemoteError& e) {
    if (const auto refusal = setting_refusal(e, plan.options)) throw UsageError(*refusal);
    throw;
  }
  if (tty) std::printf("\n");
  if (g_interrupted) {
    std::fprintf(stderr, "vemx: experiment interrupted: %zu of %zu trials are done and kept in %s; run the same command again to resume\n",
                 results.size(), total, (plan.out / "trials").c_str());
    return kRefused;
  }
  std::vector<wire::MemoryVersion> versions;
  if (!plan.memory.empty()) {
    const wire::MemoryHistory h = c->memory_history(plan.memory);
    versions.assign(h.versions().begin(), h.versions().end());
  }
  return finish_experiment(o, plan, results, versions);
}

/// What each task of a Slurm experiment runs: one trial of its submission, by vemx-explore on this node.
int cmd_slurm_task(const fs::path& submission, std::size_t index) {
  const fs::path explore = sibling_binary("vemx-explore", "explorer");
  if (explore.empty())
    throw UsageError("slurm-task: no vemx-explore beside vemx on this node (the nodes need vemx installed as the submit host has it)");
  try {
    return experiment::run_slurm_task(submission, index, explore);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--plan: ") + e.what());
  }
}

// ---- the command line ----

/// A subcommand of `parent` whose first argument, `name`, is required.
CLI::App* add_command(CLI::App* parent, const char* command, const char* about, const char* name, std::string& value, const char* help) {
  CLI::App* c = parent->add_subcommand(command, about);
  c->add_option(name, value, help)->required();
  return c;
}

/// `vemx trial ...`: its subcommands and what their options read.
struct TrialCommands {
  CLI::App *start = nullptr, *list = nullptr, *stop = nullptr, *watch = nullptr;
  std::string world = "eight_rooms", condition = "frontier", model, memory;
  std::string seed_text = "0";  // text, checked: CLI11 reads "-1" into a std::uint64_t as its largest value
  double minutes = 0.0;
  std::vector<std::string> settings;
  bool watch_it = false, record = false;
  std::string robot_kind{kSimRobot}, ros_namespace, rooms_file;
  int domain = -1;
  std::uint32_t limit = 0;
  std::string trial_id;
};

std::vector<std::string> robot_kind_list() {
  std::vector<std::string> kinds;
  for (const RobotKindSpec& k : kRobotKinds) kinds.emplace_back(k.name);
  return kinds;
}

void add_trial_commands(CLI::App& app, TrialCommands& t) {
  auto* trial = app.add_subcommand("trial", "start, list, stop and watch trials");
  trial->require_subcommand(1);
  t.start = trial->add_subcommand("start", "queue a trial");
  t.start->add_option("--world", t.world, "a shipped world (default eight_rooms); for --robot ros2 a label for the building (default building)");
  t.start->add_option("--condition", t.condition, condition_names(", ", " or ") + " (default frontier)");
  t.start->add_option("--seed", t.seed_text, "start pose and sensor noise derive from it (default 0)")->check(tool::unsigned_integer());
  t.start->add_option("--minutes", t.minutes, "robot time (default: the server's, 12)");
  t.start->add_option("--model", t.model, "tag or id of the model (default: the condition's)");
  t.start->add_option("--memory", t.memory, "attach to a server memory: lstm-learning learns into it, lstm-inference scores with its newest version");
  t.start->add_option("--set", t.settings, "override a trial setting, NAME=VALUE (e.g. exploration.frontier.gain_scale=2)");
  t.start->add_flag("--watch", t.watch_it, "watch it until it ends");
  t.start->add_flag("--record", t.record, "record it as an MCAP file of ROS 2 topics (the setting record=true; `vemx report ID --mcap FILE`)");
  t.start->add_option("--robot", t.robot_kind, "sim (the simulator, default) or ros2 (a ROS 2 robot over DDS; the server must allow it)")
      ->check(CLI::IsMember(robot_kind_list()));
  t.start->add_option("--domain", t.domain, "ros2: the robot's DDS domain (default: the server's ROS_DOMAIN_ID)")->check(CLI::Range(0, 232));
  t.start->add_option("--namespace", t.ros_namespace, "ros2: the robot's ROS 2 namespace");
  t.start->add_option("--rooms", t.rooms_file, "ros2: a rooms file (YAML, `vemx-sim rooms` writes one) for the report's rooms");
  t.list = trial->add_subcommand("list", "trials, newest first");
  t.list->add_option("--limit", t.limit, "at most this many (default 100)");
  t.stop = add_command(trial, "stop", "cancel a queued trial or end a running one", "ID", t.trial_id, "trial id");
  t.watch = add_command(trial, "watch", "SSIM, robot time and rooms of a trial, live", "ID", t.trial_id, "trial id");
}

/// The StartTrial that `vemx trial start`'s options ask for.
wire::StartTrial start_request(const TrialCommands& t) {
  wire::StartTrial start;
  start.set_world(t.world);
  start.set_condition(t.condition);
  start.set_seed(tool::to_unsigned(t.seed_text));
  start.set_minutes(t.minutes);
  start.set_model(t.model);
  start.set_memory(t.memory);
  start.set_robot(t.robot_kind);
  if (t.domain >= 0) start.set_domain(t.domain);
  start.set_ros_namespace(t.ros_namespace);
  if (!t.rooms_file.empty()) {
    std::ifstream in(t.rooms_file);
    if (!in) throw UsageError("--rooms: cannot read " + t.rooms_file);
    start.set_rooms_yaml(std::string(std::istreambuf_iterator<char>(in), {}));
  }
  if (t.robot_kind == kRos2Robot && t.start->get_option("--world")->count() == 0) start.set_world("building");  // a label for a real building
  for (const auto& s : t.settings) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--set: '" + s + "' is not NAME=VALUE");
    (*start.mutable_options())[s.substr(0, eq)] = s.substr(eq + 1);
  }
  if (t.record) (*start.mutable_options())["record"] = "true";
  return start;
}

/// Runs the parsed `trial` subcommand; nothing when another was parsed.
std::optional<int> run_trial_commands(const Options& o, const TrialCommands& t) {
  if (t.start->parsed()) return cmd_trial_start(o, start_request(t), t.watch_it);
  if (t.list->parsed()) return cmd_trial_list(o, t.limit);
  if (t.stop->parsed()) return cmd_trial_stop(o, t.trial_id);
  if (t.watch->parsed()) {
    const auto c = connect(o);
    return watch(*c, t.trial_id, o);
  }
  return std::nullopt;
}

/// `vemx report` and `vemx map`.
struct ReportCommands {
  CLI::App *report = nullptr, *map = nullptr;
  std::string trial_id, png_dir, mcap_file, png_file;
  bool as_json = false, as_csv = false;
};

void add_report_commands(CLI::App& app, ReportCommands& r) {
  r.report = add_command(&app, "report", "a finished trial's report", "ID", r.trial_id, "trial id");
  r.report->add_flag("--json", r.as_json, "the report.json of vemx-explore");
  r.report->add_flag("--csv", r.as_csv, "the time series as CSV");
  r.report->add_option("--png", r.png_dir,
                       "write map.png, report.json and the map as Nav2's map_saver writes it (map.pgm, map.yaml) into this folder");
  r.report->add_option("--mcap", r.mcap_file, "write the trial's MCAP recording (ROS 2 topics; Foxglove, ros2 bag) to this file");

  r.map = add_command(&app, "map", "a trial's final map as PNG", "ID", r.trial_id, "trial id");
  r.map->add_option("--png", r.png_file, "file to write")->required();
}

std::optional<int> run_report_commands(const Options& o, const ReportCommands& r) {
  if (r.report->parsed()) return cmd_report(o, r.trial_id, r.as_json, r.as_csv, r.png_dir, r.mcap_file);
  if (r.map->parsed()) return cmd_map(o, r.trial_id, r.png_file);
  return std::nullopt;
}

/// `vemx model ...`.
struct ModelCommands {
  CLI::App *list = nullptr, *upload = nullptr, *download = nullptr, *tag_it = nullptr, *swap = nullptr;
  std::string file, tag, role, reference, trial_id;
};

void add_model_commands(CLI::App& app, ModelCommands& m) {
  auto* models = app.add_subcommand("model", "list, upload, download, tag and swap checkpoints");
  models->require_subcommand(1);
  m.list = models->add_subcommand("list", "every stored model with its tags");
  m.upload = add_command(models, "upload", "upload FILE (its manifest FILE.json beside it)", "FILE", m.file, "checkpoint");
  m.upload->add_option("--tag", m.tag, "tag it once stored");
  m.download = add_command(models, "download", "download a model to FILE (and FILE.json)", "MODEL", m.reference, "tag or id");
  m.download->add_option("FILE", m.file, "file to write")->required();
  m.tag_it = add_command(models, "tag", "point TAG at a model", "MODEL", m.reference, "tag or id");
  m.tag_it->add_option("TAG", m.tag, "tag")->required();
  m.swap = add_command(models, "swap", "make a model a role's default, or the model of a running trial", "MODEL", m.reference, "tag or id");
  auto* swap_role = m.swap->add_option("--role", m.role, "baseline-convlstm or baseline-vae");
  auto* swap_trial = m.swap->add_option("--trial", m.trial_id, "a running trial");
  swap_role->excludes(swap_trial);
}

std::optional<int> run_model_commands(const Options& o, const ModelCommands& m) {
  if (m.list->parsed()) return cmd_model_list(o);
  if (m.upload->parsed()) return cmd_model_upload(o, m.file, m.tag);
  if (m.download->parsed()) return cmd_model_download(o, m.reference, m.file);
  if (m.tag_it->parsed()) {
    const auto c = connect(o);
    return print_model(o, c->tag_model(m.reference, m.tag), ("tagged " + m.tag + ":").c_str());
  }
  if (m.swap->parsed()) {
    const auto c = connect(o);
    const auto swapped = c->swap_model(m.reference, m.role, m.trial_id);
    if (o.json_output)
      std::cout << json{{"model_id", swapped.model_id()}, {"role", swapped.role()}, {"trial_id", swapped.trial_id()}}.dump() << "\n";
    else
      std::printf("swapped in %s for %s\n", swapped.model_id().c_str(),
                  swapped.trial_id().empty() ? swapped.role().c_str() : swapped.trial_id().c_str());
    return kOk;
  }
  return std::nullopt;
}

/// `vemx memory ...`.
struct MemoryCommands {
  CLI::App *create = nullptr, *list = nullptr, *history = nullptr, *snapshot = nullptr, *reset = nullptr, *remove = nullptr;
  std::string name, from, to, tag;
};

void add_memory_commands(CLI::App& app, MemoryCommands& m) {
  auto* memories = app.add_subcommand("memory", "the server's named episodic memories: create, list, history, snapshot, reset, delete");
  memories->require_subcommand(1);
  m.create = add_command(memories, "create", "a memory whose first version is a model", "NAME", m.name, "1-64 characters of a-z, 0-9, '-', '_', '.'");
  m.create->add_option("--from", m.from, "the model's tag or id (e.g. baseline-convlstm)")->required();
  m.list = memories->add_subcommand("list", "every memory: its version, model, clips learnt, held-out SSIM, trials attached");
  m.history = add_command(memories, "history", "a memory's versions, oldest first, with their parents", "NAME", m.name, "memory");
  m.snapshot = add_command(memories, "snapshot", "tag the current version's model in the model store", "NAME", m.name, "memory");
  m.snapshot->add_option("--tag", m.tag, "tag")->required();
  m.reset = add_command(memories, "reset", "a new version with an older version's model (or a model of its lineage)", "NAME", m.name, "memory");
  m.reset->add_option("--to", m.to, "a version (3 or v3) or a model's tag or id")->required();
  m.remove = add_command(memories, "delete", "forget a memory and its history (its models stay in the store)", "NAME", m.name, "memory");
}

std::optional<int> run_memory_commands(const Options& o, const MemoryCommands& m) {
  if (m.list->parsed()) return cmd_memory_list(o);
  if (m.history->parsed()) return cmd_memory_history(o, m.name);
  if (m.create->parsed()) return print_memory(o, connect(o)->create_memory(m.name, m.from));
  if (m.snapshot->parsed()) return print_version(o, connect(o)->snapshot_memory(m.name, m.tag), "tagged " + m.tag);
  if (m.reset->parsed()) return print_version(o, connect(o)->reset_memory(m.name, m.to), "reset");
  if (m.remove->parsed()) {
    connect(o)->delete_memory(m.name);
    if (o.json_output)
      std::cout << json{{"deleted", m.name}}.dump() << "\n";
    else
      std::printf("deleted memory %s\n", m.name.c_str());
    return kOk;
  }
  return std::nullopt;
}

/// `vemx experiment` and `vemx slurm-task`.
struct ExperimentCommands {
  CLI::App *experiment = nullptr, *slurm_task = nullptr;
  CLI::Option *trials_option = nullptr, *collect_option = nullptr;
  ExperimentArgs args;
  std::string task_plan;
  std::string task_index = "0";
};

void add_experiment_commands(CLI::App& app, ExperimentCommands& e) {
  e.experiment = app.add_subcommand("experiment", "the paper's experiment: every condition on the same seeds, the summary and its figures");
  ExperimentArgs& ex = e.args;
  CLI::App& cmd = *e.experiment;
  cmd.add_option("--conditions", ex.conditions, "comma-separated (default " + condition_names(",", ",") + ")");
  e.trials_option = cmd.add_option("--trials", ex.trials, "trials per condition, seeds 1..N unless --seeds (default 10)");
  cmd.add_option("--seeds", ex.seeds, "seeds, e.g. 1-10 or 101-110 or 1,5,9");
  cmd.add_option("--minutes", ex.minutes, "robot time per trial (default 12)");
  cmd.add_option("--world", ex.world, "a shipped world (default eight_rooms)");
  cmd.add_option("--parallel", ex.parallel, "trials at once (default 2; the server it starts gets as many workers)");
  cmd.add_option("--set", ex.settings, "a trial setting for every trial, NAME=VALUE");
  cmd.add_option("--memory", ex.memory,
                 "a server memory the lstm-learning trials learn into one after another (created from baseline-convlstm if new)");
  cmd.add_option("--out", ex.out, "folder for plan.json, summary.md, summary.json, the figures and every report");
  cmd.add_option("--backend", ex.backend, "server (default: a vemx-server, --server's or one of its own) or slurm (a job array)");
  cmd.add_option("--partition", ex.slurm.partition, "slurm: the partition (default: the cluster's)");
  cmd.add_option("--array-limit", ex.slurm.array_limit, "slurm: at most N trials at once (default: no limit of vemx's)");
  cmd.add_option("--sbatch-arg", ex.slurm.sbatch_args, "slurm: one more sbatch option, e.g. --sbatch-arg=--time=30 (repeatable)")
      ->allow_extra_args(false);
  e.collect_option =
      cmd.add_option("--collect", ex.collect, "the summary and figures of whatever reports DIR holds, naming the trials still missing");
  cmd.footer(
      "Without --server it starts a vemx-server of its own (data in OUT/server). An interrupted experiment keeps the\n"
      "reports it finished in OUT/trials: the same command again resumes it. With another --world, --minutes, --set or\n"
      "--memory it is refused (exit 2, naming each), since its summary would label those reports with settings they did\n"
      "not run with.\n"
      "--backend slurm submits the trials without a report as one Slurm job array (sbatch) and follows it with squeue;\n"
      "each task runs one trial with vemx-explore on its node. OUT must be on storage every node shares, at the same path.");

  e.slurm_task = app.add_subcommand("slurm-task", "one trial of a Slurm experiment's submission (what each array task runs)");
  e.slurm_task->add_option("--plan", e.task_plan, "OUT/slurm/submission-K.json")->required();
  e.slurm_task->add_option("--index", e.task_index, "the array task id: which trial of it")->required()->check(tool::unsigned_integer());
}

std::optional<int> run_experiment_commands(const Options& o, ExperimentCommands& e, bool server_named) {
  if (e.slurm_task->parsed()) return cmd_slurm_task(e.task_plan, tool::to_unsigned(e.task_index));
  if (!e.experiment->parsed()) return std::nullopt;
  e.args.trials_given = e.trials_option->count() > 0;
  if (e.collect_option->count() > 0)
    for (const char* name : {"--conditions", "--trials", "--seeds", "--minutes", "--world", "--parallel", "--set", "--memory", "--out", "--backend",
                             "--partition", "--array-limit", "--sbatch-arg"})
      if (e.experiment->get_option(name)->count() > 0)
        throw UsageError(std::string("--collect: the plan comes from DIR/plan.json; give --collect alone, without ") + name);
  return cmd_experiment(o, e.args, server_named);
}

void add_common_options(CLI::App& app, Options& o) {
  app.require_subcommand(1);
  app.fallthrough();  // the common options work before or after the subcommand
  app.footer(
      "Exit codes: 0 ok; 1 the server refused (its error code is printed), or a watched trial failed (with why); 2 usage or input error\n"
      "(a --set the server refuses included); 3 connection failed or lost (also under a watch or an experiment).\n"
      "Examples:\n  vemx status\n  vemx trial start --world eight_rooms --condition frontier --seed 1 --minutes 12 --watch\n"
      "  vemx report t000001 --png out/\n  vemx model upload baseline-convlstm.pt --tag baseline-convlstm");
  app.add_option("--server", o.server, "HOST:PORT of vemx-server (default 127.0.0.1:7878)");
  app.add_option("--token-file", o.token_file, "file whose first line is the server's token");
  app.add_flag("--tls", o.tls.enabled, "speak TLS to a server started with --tls-cert (its certificate is verified)");
  app.add_option("--ca", o.tls.ca_file, "PEM file of the CA certificates that TLS trusts (implies --tls; default: the system's)")
      ->check(CLI::ExistingFile);
  app.add_flag("--json", o.json_output, "machine-readable output on stdout");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx: drive a vemx-server from the command line"};
  Options o;
  add_common_options(app, o);
  auto* status = app.add_subcommand("status", "the server's uptime, trials, workers and models");
  TrialCommands trial;
  add_trial_commands(app, trial);
  ReportCommands report;
  add_report_commands(app, report);
  ModelCommands model;
  add_model_commands(app, model);
  MemoryCommands memory;
  add_memory_commands(app, memory);
  ExperimentCommands experiment;
  add_experiment_commands(app, experiment);

  return tool::run(
      "vemx", app, argc, argv,
      [&] {
    if (model.swap->parsed() && model.role.empty() && model.trial_id.empty()) throw UsageError("model swap: give --role or --trial");
    if (status->parsed()) return cmd_status(o);
    std::optional<int> code = run_experiment_commands(o, experiment, app.get_option("--server")->count() > 0);
    if (!code) code = run_trial_commands(o, trial);
    if (!code) code = run_report_commands(o, report);
    if (!code) code = run_model_commands(o, model);
    if (!code) code = run_memory_commands(o, memory);
    return code.value_or(kUsage);
      },
      {tool::exit_rule<client::RemoteError>(kRefused, "the server refused: "), tool::exit_rule<client::ConnectionError>(kConnection),
       tool::exit_rule<std::runtime_error>(kRefused)},  // e.g. a trial of an experiment that failed
      kConnection);
}
