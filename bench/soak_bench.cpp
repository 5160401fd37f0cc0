// vemx-bench-soak: 64 clients against one vemx-server (a child process, on loopback) for a bounded time,
// while trials run: 16 subscribers to every trial, 16 healthy Status pollers, 8 report pullers,
// 4 uploaders, 8 trial starters, 4 stoppers and 8 abusive connections (no Hello, garbage, a length prefix
// over the limit, pipelined downloads never read, uploads dropped midway). Prints one JSON object: trial
// ends lost (each subscriber must see the End of every trial that ended), unexpected errors, the server's
// RSS at the start and the end, and the healthy Status round trip's p50/p99.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "percentile.hpp"
#include "vemx/client/client.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/proto/frame.hpp"

using namespace vemx;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {

using bench::percentile;

long rss_mib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6)) / 1024;
  return -1;
}

struct Counters {
  std::mutex mutex;
  std::map<std::string, int> unexpected;  ///< "what: error" -> count
  std::atomic<int> started{0}, queue_full{0}, stopped{0}, reports{0}, uploads{0}, abuses{0};
  void refused(const std::string& what, const std::string& error) {
    std::lock_guard lock(mutex);
    ++unexpected[what + ": " + error.substr(0, 120)];
  }
};

/// Raw bytes to the server: the abusive connections.
int raw_connect(std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void raw_send(int fd, const std::string& bytes) { [[maybe_unused]] auto n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL); }

std::string hello_frame() {
  wire::Envelope e;
  e.set_request_id(1);
  e.mutable_hello()->add_versions(wire::PROTOCOL_VERSION_1);
  return proto::encode_frame(e);
}

/// Starts vemx-server in `dir` (its log there) and reads the port it listens on from the log: 0 if it does not start.
std::uint16_t start_server(const std::string& server_bin, const fs::path& dir, pid_t& server) {
  const fs::path log = dir / "server.log";
  server = ::fork();
  if (server == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    const std::string data = (dir / "data").string();
    ::execl(server_bin.c_str(), server_bin.c_str(), "--listen", "127.0.0.1:0", "--data", data.c_str(), "--workers", "2", nullptr);
    ::_exit(127);
  }
  std::uint16_t port = 0;
  for (int i = 0; i < 2400 && port == 0; ++i) {  // 2 min: a server started under a profiler is slow to start
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream in(log);
    for (std::string line; std::getline(in, line);)
      if (const auto at = line.find("listening on 127.0.0.1:"); at != std::string::npos) port = std::uint16_t(std::stoi(line.substr(at + 23)));
  }
  if (port == 0) std::cerr << "vemx-bench-soak: the server did not start (" << log << ")\n";
  return port;
}

/// A subscriber to every trial: the End events it sees.
struct Subscriber {
  explicit Subscriber(const client::Endpoint& endpoint) : client(client::Client::connect(endpoint)) {
    client->on_event([this](const wire::TrialEvent& e) {
      if (e.has_end()) {
        std::lock_guard lock(mutex);
        ends.insert(e.trial_id());
      }
    });
    client->subscribe("", {wire::SSIM, wire::POSE, wire::EVENTS, wire::MAP}, 0.5);
  }
  std::unique_ptr<client::Client> client;
  std::mutex mutex;
  std::set<std::string> ends;
};

std::vector<std::unique_ptr<Subscriber>> subscribe(const client::Endpoint& endpoint, int count) {
  std::vector<std::unique_ptr<Subscriber>> subscribers;
  for (int i = 0; i < count; ++i) subscribers.push_back(std::make_unique<Subscriber>(endpoint));
  return subscribers;
}

/// What the client threads share: where the server is, until when they run, and what they count.
struct Soak {
  client::Endpoint endpoint;
  Clock::time_point deadline;
  Counters counters;
  std::mutex ends_mutex;
  std::set<std::string> started_trials;
  std::mutex latency_mutex;
  std::vector<double> status_ms;  ///< the healthy Status round trips
  std::vector<std::thread> threads;

  bool running() const { return Clock::now() < deadline; }

  /// `count` threads each running `body(i)` on a client of its own; what it throws counts as unexpected under `what`.
  template <typename Body>
  void add_clients(int count, const char* what, Body body) {
    for (int i = 0; i < count; ++i)
      threads.emplace_back([this, i, what, body] {
        try {
          const auto c = client::Client::connect(endpoint);
          body(*c, i);
        } catch (const std::exception& e) {
          counters.refused(what, e.what());
        }
      });
  }
};

/// Healthy pollers: Status every 50 ms.
void add_pollers(Soak& soak, int count) {
  soak.add_clients(count, "status", [&soak](client::Client& c, int) {
    while (soak.running()) {
      const auto t0 = Clock::now();
      c.status();
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      {
        std::lock_guard lock(soak.latency_mutex);
        soak.status_ms.push_back(ms);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
}

/// Trial starters: short frontier and lstm-inference trials while the queue has room.
void add_starters(Soak& soak, int count) {
  soak.add_clients(count, "starter", [&soak](client::Client& c, int i) {
    std::uint64_t seed = 1000 + i;
    while (soak.running()) {
      wire::StartTrial s;
      s.set_world("eight_rooms");
      s.set_condition(seed % 4 == 0 ? "lstm-inference" : "frontier");
      s.set_seed(seed);
      s.set_minutes(0.3);
      seed += 8;
      try {
        const auto started = c.start_trial(s);
        ++soak.counters.started;
        std::lock_guard lock(soak.ends_mutex);
        soak.started_trials.insert(started.trial_id());
      } catch (const client::RemoteError& e) {
        if (e.code() == wire::QUEUE_FULL)
          ++soak.counters.queue_full;
        else
          soak.counters.refused("start_trial", e.what());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(400));
    }
  });
}

/// Stoppers: stop a random trial they see running.
void add_stoppers(Soak& soak, int count) {
  soak.add_clients(count, "stopper", [&soak](client::Client& c, int i) {
    std::mt19937 rng(i);
    while (soak.running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      std::vector<std::string> running;
      for (const auto& t : c.list_trials(50))
        if (t.state() == "running") running.push_back(t.trial_id());
      if (running.empty()) continue;
      try {
        c.stop_trial(running[rng() % running.size()]);
        ++soak.counters.stopped;
      } catch (const client::RemoteError& e) {
        if (e.code() != wire::FAILED_PRECONDITION) soak.counters.refused("stop_trial", e.what());  // ended meanwhile: expected
      }
    }
  });
}

/// Report pullers: the newest finished trials' reports with their files, checked against the header.
void add_report_pullers(Soak& soak, int count) {
  soak.add_clients(count, "report", [&soak](client::Client& c, int i) {
    std::mt19937 rng(100 + i);
    while (soak.running()) {
      for (const auto& t : c.list_trials(100000)) {
        if ((t.state() != "finished" && t.state() != "stopped") || rng() % 4) continue;
        const auto report = c.get_report(t.trial_id(), true);
        for (const auto& f : report.header.files())
          if (report.files.at(f.name()).size() != f.size()) soak.counters.refused("get_report", "a file of the wrong size");
        ++soak.counters.reports;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  });
}

/// Uploaders: the shipped ConvLSTM's weights back again (the store keeps one copy).
void add_uploaders(Soak& soak, int count) {
  soak.add_clients(count, "upload", [&soak](client::Client& c, int) {
    const auto [info, weights] = c.download_model("baseline-convlstm");
    while (soak.running()) {
      if (c.upload_model(weights, info.manifest_json()).id() != info.id()) soak.counters.refused("upload", "another id");
      ++soak.counters.uploads;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  });
}

/// One abusive connection's bytes, the abuse `kind` of four.
void abuse(int fd, int kind, const Soak& soak) {
  switch (kind) {
    case 0:  // never says Hello, sends a byte a second for 3 s
      for (int k = 0; k < 3 && soak.running(); ++k) {
        raw_send(fd, "x");
        std::this_thread::sleep_for(std::chrono::seconds(1));
      }
      break;
    case 1:  // garbage after Hello, then a length prefix over the limit
      raw_send(fd, hello_frame() + std::string("\x00\x00\x00\x05garbage", 11) + std::string("\x7f\xff\xff\xff", 4));
      break;
    case 2: {  // 30 pipelined downloads of the 15 MB VAE, never read
      std::string frames = hello_frame();
      for (int k = 0; k < 30; ++k) {
        wire::Envelope d;
        d.set_request_id(10 + k);
        d.mutable_download_model()->set_model("baseline-vae");
        frames += proto::encode_frame(d);
      }
      raw_send(fd, frames);
      std::this_thread::sleep_for(std::chrono::seconds(2));
      break;
    }
    case 3: {  // an upload of 200 MiB declared, 1 MiB sent, then gone
      wire::Envelope u;
      u.set_request_id(2);
      u.mutable_upload_model()->set_size(200u << 20);
      u.mutable_upload_model()->set_sha256(std::string(64, 'a'));
      u.mutable_upload_model()->set_manifest_json(
          R"({"format_version":1,"architecture":"convlstm","hyperparameters":{},"input_size":64,"training_world":"x","steps":1,"final_ssim":0.5,"parent":"","created_utc":"","command":""})");
      wire::Envelope chunk;
      chunk.set_request_id(3);
      chunk.mutable_upload_chunk()->set_upload_id(1);
      chunk.mutable_upload_chunk()->set_data(std::string(1u << 20, 'x'));
      raw_send(fd, hello_frame() + proto::encode_frame(u) + proto::encode_frame(chunk));
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      break;
    }
  }
}

/// Abusers, each a different abuse, again and again.
void add_abusers(Soak& soak, std::uint16_t port, int count) {
  for (int i = 0; i < count; ++i)
    soak.threads.emplace_back([&soak, port, i] {
      while (soak.running()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // ten abusive connections a second each
        const int fd = raw_connect(port);
        if (fd < 0) continue;
        abuse(fd, i % 4, soak);
        ::close(fd);
        ++soak.counters.abuses;
      }
    });
}

/// The server's RSS while the clients run.
struct RssSamples {
  long peak = 0;
  std::vector<long> every_10_s;  // flat once the trials' models are loaded, or a leak
};

RssSamples sample_rss(pid_t server, long rss_start, const Soak& soak) {
  RssSamples rss{rss_start, {}};
  for (auto next = Clock::now() + std::chrono::seconds(10); soak.running();) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    rss.peak = std::max(rss.peak, rss_mib(server));
    if (Clock::now() >= next) {
      rss.every_10_s.push_back(rss_mib(server));
      next += std::chrono::seconds(10);
    }
  }
  return rss;
}

/// Lets the trials still running end (0.3 minutes each, two workers), then returns those of the started trials that ended.
std::set<std::string> ended_trials(client::Client& control, const std::set<std::string>& started_trials) {
  for (int i = 0; i < 600; ++i) {
    const auto s = control.status();
    if (s.trials_running() == 0 && s.trials_queued() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::set<std::string> ended;
  for (const auto& t : control.list_trials(100000))
    if (started_trials.count(t.trial_id()) && t.state() != "queued" && t.state() != "running") ended.insert(t.trial_id());
  return ended;
}

/// The ends of `ended` trials that the subscribers did not see, summed over them.
int lost_ends(std::vector<std::unique_ptr<Subscriber>>& subscribers, const std::set<std::string>& ended) {
  int lost = 0;
  for (auto& s : subscribers) {
    std::lock_guard lock(s->mutex);
    for (const auto& id : ended) lost += !s->ends.count(id);
  }
  return lost;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx-bench-soak: 64 clients mixing streams, status, reports, uploads, stops and abuse against running trials"};
  double seconds = 180;
  std::string server_bin;
  app.add_option("--seconds", seconds, "how long the clients run (default 180)")->check(CLI::Range(5.0, 3600.0));
  app.add_option("--server-bin", server_bin, "vemx-server to start (default: the build's, beside this bench)");
  app.set_version_flag("--version", "vemx-bench-soak " + vemx::tool::version(), "print the version and exit");
  CLI11_PARSE(app, argc, argv);
  if (server_bin.empty()) server_bin = (fs::canonical("/proc/self/exe").parent_path().parent_path() / "server" / "vemx-server").string();

  const fs::path dir = fs::temp_directory_path() / ("vemx-soak-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  pid_t server = 0;
  const std::uint16_t port = start_server(server_bin, dir, server);
  if (port == 0) return 1;
  Soak soak;
  soak.endpoint = client::Endpoint{"127.0.0.1", port};
  const long rss_start = rss_mib(server);
  soak.deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));

  auto subscribers = subscribe(soak.endpoint, 16);
  add_pollers(soak, 16);
  add_starters(soak, 8);
  add_stoppers(soak, 4);
  add_report_pullers(soak, 8);
  add_uploaders(soak, 4);
  add_abusers(soak, port, 8);
  const RssSamples rss = sample_rss(server, rss_start, soak);
  for (auto& t : soak.threads) t.join();

  const auto control = client::Client::connect(soak.endpoint);
  const std::set<std::string> ended = ended_trials(*control, soak.started_trials);
  const int lost = lost_ends(subscribers, ended);
  const long rss_end = rss_mib(server);
  int unexpected = 0;
  nlohmann::json unexpected_json = nlohmann::json::object();
  for (const auto& [what, n] : soak.counters.unexpected) {
    unexpected += n;
    unexpected_json[what] = n;
  }
  const Counters& counters = soak.counters;
  const std::vector<double>& status_ms = soak.status_ms;
  nlohmann::json out = {
      {"seconds", seconds},
      {"clients", 64},
      {"trials_started", counters.started.load()},
      {"trials_ended", ended.size()},
      {"trial_ends_lost", lost},
      {"queue_full", counters.queue_full.load()},
      {"stops", counters.stopped.load()},
      {"reports_pulled", counters.reports.load()},
      {"uploads", counters.uploads.load()},
      {"abusive_connections", counters.abuses.load()},
      {"unexpected_errors", unexpected},
      {"unexpected", unexpected_json},
      {"server_rss_mib", {{"start", rss_start}, {"every_10_s", rss.every_10_s}, {"peak", rss.peak}, {"end", rss_end}}},
      {"healthy_status_ms", {{"count", status_ms.size()}, {"p50", percentile(status_ms, 0.5)}, {"p99", percentile(status_ms, 0.99)}}},
  };
  std::cout << out.dump(2) << std::endl;
  subscribers.clear();
  ::kill(server, SIGTERM);
  int status = 0;
  ::waitpid(server, &status, 0);
  fs::remove_all(dir);
  return lost == 0 && unexpected == 0 ? 0 : 1;
}
