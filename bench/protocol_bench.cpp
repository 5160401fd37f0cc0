// vemx-bench-protocol: the server's latency on loopback, server and clients in one process.
//  - ServerStatus round trips through the C++ client, one after another: p50 and p99.
//  - Fan-out: while a trial runs, 1 and then 64 subscribers receive its telemetry; the latency of each
//    event from the moment the server queued it (TrialEvent.published_unix_us) to its arrival at a
//    subscriber, p50 and p99, and the drops. Prints one JSON object.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>

#include "percentile.hpp"
#include "vemx/client/client.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/server/server.hpp"

using namespace vemx;
using Clock = std::chrono::steady_clock;

namespace {

using bench::percentile;

std::uint64_t now_unix_us() {
  return std::uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

struct FanOut {
  std::vector<double> latency_ms;
  std::uint64_t dropped = 0;
  std::size_t events = 0;
  double trial_wall_s = 0.0;
};

FanOut fan_out(const client::Endpoint& endpoint, int subscribers, double minutes, std::uint64_t seed) {
  struct Subscriber {
    std::unique_ptr<client::Client> client;
    std::mutex mutex;
    std::vector<double> latency_ms;
    std::uint64_t dropped = 0;
    std::atomic<bool> ended{false};
  };
  std::vector<std::unique_ptr<Subscriber>> subs;
  for (int i = 0; i < subscribers; ++i) {
    auto s = std::make_unique<Subscriber>();
    s->client = client::Client::connect(endpoint);
    Subscriber* raw = s.get();
    s->client->on_event([raw](const wire::TrialEvent& e) {
      const double ms = (double(now_unix_us()) - double(e.published_unix_us())) / 1000.0;
      std::lock_guard lock(raw->mutex);
      raw->latency_ms.push_back(ms);
      raw->dropped = std::max(raw->dropped, e.dropped());
      if (e.has_end()) raw->ended = true;
    });
    s->client->subscribe("", {wire::SSIM, wire::POSE, wire::EVENTS});
    subs.push_back(std::move(s));
  }
  const auto control = client::Client::connect(endpoint);
  wire::StartTrial start;
  start.set_world("eight_rooms");
  start.set_condition("frontier");
  start.set_seed(seed);
  start.set_minutes(minutes);
  const auto begin = Clock::now();
  control->start_trial(start);
  for (auto& s : subs)
    while (!s->ended && Clock::now() - begin < std::chrono::minutes(5)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  FanOut out;
  out.trial_wall_s = std::chrono::duration<double>(Clock::now() - begin).count();
  for (auto& s : subs) {
    std::lock_guard lock(s->mutex);
    out.latency_ms.insert(out.latency_ms.end(), s->latency_ms.begin(), s->latency_ms.end());
    out.dropped += s->dropped;
  }
  out.events = out.latency_ms.size();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx-bench-protocol: ServerStatus round trips and telemetry fan-out on loopback"};
  int round_trips = 2000, subscribers = 64;
  double minutes = 6.0;
  bool json_only = false;
  app.add_option("--round-trips", round_trips, "ServerStatus calls (default 2000)")->check(CLI::Range(10, 1000000));
  app.add_option("--subscribers", subscribers, "subscribers of the fan-out (default 64)")->check(CLI::Range(1, 1000));
  app.add_option("--minutes", minutes, "robot time of each fan-out trial (default 6)")->check(CLI::Range(0.1, 120.0));
  app.add_flag("--json", json_only, "print only the JSON object");
  app.set_version_flag("--version", "vemx-bench-protocol " + vemx::tool::version(), "print the version and exit");
  CLI11_PARSE(app, argc, argv);

  const auto data = std::filesystem::temp_directory_path() / ("vemx-bench-protocol-" + std::to_string(::getpid()));
  std::filesystem::remove_all(data);
  server::ServerConfig config;
  config.listen_port = 0;
  config.data_dir = data;
  config.workers = 1;
  server::Server server(config);
  std::thread serving([&] { server.run(); });
  const client::Endpoint endpoint{"127.0.0.1", server.port()};

  std::vector<double> rtt_ms;
  {
    const auto c = client::Client::connect(endpoint);
    for (int i = 0; i < 50; ++i) c->status();  // warm-up
    for (int i = 0; i < round_trips; ++i) {
      const auto t = Clock::now();
      c->status();
      rtt_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
    }
  }
  const FanOut one = fan_out(endpoint, 1, minutes, 21);
  const FanOut many = fan_out(endpoint, subscribers, minutes, 21);
  server.stop();
  serving.join();
  std::filesystem::remove_all(data);

  const nlohmann::json result = {
      {"status_round_trips", round_trips},
      {"status_rtt_p50_ms", percentile(rtt_ms, 0.50)},
      {"status_rtt_p99_ms", percentile(rtt_ms, 0.99)},
      {"fanout_streams", "ssim, pose, events of a frontier trial (the frontier condition has no SSIM; pose is 10 Hz of robot time)"},
      {"fanout_trial_minutes", minutes},
      {"fanout_1_events", one.events},
      {"fanout_1_p50_ms", percentile(one.latency_ms, 0.50)},
      {"fanout_1_p99_ms", percentile(one.latency_ms, 0.99)},
      {"fanout_1_dropped", one.dropped},
      {"fanout_1_trial_wall_s", one.trial_wall_s},
      {"fanout_subscribers", subscribers},
      {"fanout_n_events", many.events},
      {"fanout_n_p50_ms", percentile(many.latency_ms, 0.50)},
      {"fanout_n_p99_ms", percentile(many.latency_ms, 0.99)},
      {"fanout_n_added_p99_ms", percentile(many.latency_ms, 0.99) - percentile(one.latency_ms, 0.99)},
      {"fanout_n_dropped", many.dropped},
      {"fanout_n_trial_wall_s", many.trial_wall_s}};
  if (!json_only)
    std::printf(
        "ServerStatus round trip: p50 %.3f ms, p99 %.3f ms (%d calls)\nfan-out, 1 subscriber: p99 %.3f ms, %llu dropped\n"
        "fan-out, %d subscribers: p50 %.3f ms, p99 %.3f ms (added %.3f ms), %llu dropped, trial %.1f s wall (alone %.1f s)\n",
        percentile(rtt_ms, 0.5), percentile(rtt_ms, 0.99), round_trips, percentile(one.latency_ms, 0.99),
        static_cast<unsigned long long>(one.dropped), subscribers, percentile(many.latency_ms, 0.5), percentile(many.latency_ms, 0.99),
        percentile(many.latency_ms, 0.99) - percentile(one.latency_ms, 0.99), static_cast<unsigned long long>(many.dropped), many.trial_wall_s,
        one.trial_wall_s);
  std::cout << result.dump() << std::endl;
  return 0;
}
