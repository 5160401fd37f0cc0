// vemx-bench-ros2: a frontier trial on the emulated TurtleBot3 over DDS on loopback, as vemx-server runs one,
// timed from the wire: a passive listener (a third participant, as RViz2 would be) stamps each /scan and
// each /cmd_vel as it arrives; a scan's latency is the time to the first cmd_vel after it. Then the emulator
// alone, camera on, at the rates asked: the real-time factor it sustains. Prints JSON.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <future>
#include <iostream>
#include <mutex>
#include <thread>
#include <vector>

#include "dds.hpp"
#include "messages.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/ros2/emulator.hpp"
#include "vemx/ros2_trial/ros2_host.hpp"
#include "vemx/sim/sim_robot.hpp"

using namespace vemx;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kLoopback =
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>";

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}

/// The emulated robot on a thread of its own (the simulator's EGL context lives there).
struct Emulated {
  Emulated(int domain, double rate, bool camera, double seconds) {
    thread = std::thread([=, this] {
      sim::SimConfig sc;
      sc.seed = 2;
      sc.camera.enabled = camera;
      sim::SimRobot sim(sim::load_world("eight_rooms"), sc);
      ros2::EmulatorConfig c;
      c.domain_id = domain;
      c.rate = rate;
      ros2::RobotEmulator emulator(sim, c);
      stats = emulator.run(stop, seconds);
    });
  }
  ~Emulated() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  std::atomic<bool> stop{false};
  ros2::EmulatorStats stats;
  std::thread thread;
};

nlohmann::json latency(int domain, double rate, double seconds) {
  Emulated emulated(domain, rate, false, seconds + 30.0);
  // The listener: arrival times of scans and commands.
  ros2::dds::Participant listener(domain);
  ros2::dds::Reader<ros2::msg::LaserScan> scans(listener, sensor_msgs_msg_dds__LaserScan__desc, "rt/scan", ros2::dds::kSensorQos);
  ros2::dds::Reader<ros2::msg::Twist> commands(listener, geometry_msgs_msg_dds__Twist__desc, "rt/cmd_vel", ros2::dds::kDefaultQos);
  std::atomic<bool> listening{true};
  std::mutex mutex;
  std::vector<double> scan_s, command_s;
  const auto t0 = Clock::now();
  std::thread listen([&] {
    const dds_entity_t waitset = dds_create_waitset(listener.id());
    dds_waitset_attach(waitset, dds_create_readcondition(scans.id(), DDS_ANY_STATE), 0);
    dds_waitset_attach(waitset, dds_create_readcondition(commands.id(), DDS_ANY_STATE), 1);
    while (listening) {
      dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(20));
      const double now = std::chrono::duration<double>(Clock::now() - t0).count();
      std::lock_guard lock(mutex);
      scans.take([&](const ros2::msg::LaserScan&) { scan_s.push_back(now); });
      commands.take([&](const ros2::msg::Twist&) { command_s.push_back(now); });
    }
  });
  // The trial, as the server's worker runs it.
  explorer::TrialConfig config;
  config.world = "bench";
  config.condition = explorer::Condition::frontier;
  config.duration_s = seconds;
  config.robot.kind = "ros2";
  config.robot.domain_id = domain;
  config.robot.options = {{"robot.use_sim_time", "true"}};
  ros2_trial::Ros2Host host;
  explorer::TrialReport report;
  {
    explorer::HostedTrial hosted = host.open(config, std::nullopt);
    explorer::Trial trial(config, *hosted.robot, std::move(hosted.rooms));
    report = trial.run();
  }
  listening = false;
  listen.join();
  // Each scan's latency: to the first command after it (and before the next scan).
  std::vector<double> ms;
  std::size_t c = 0;
  for (std::size_t i = 0; i < scan_s.size(); ++i) {
    while (c < command_s.size() && command_s[c] < scan_s[i]) ++c;
    if (c == command_s.size()) break;
    if (i + 1 < scan_s.size() && command_s[c] >= scan_s[i + 1]) continue;
    ms.push_back((command_s[c] - scan_s[i]) * 1e3);
  }
  return {{"rate", rate},
          {"robot_time_s", report.summary.sim_time_s},
          {"scans", scan_s.size()},
          {"commands", command_s.size()},
          {"latencies", ms.size()},
          {"scan_to_cmd_vel_ms_p50", percentile(ms, 0.5)},
          {"scan_to_cmd_vel_ms_p99", percentile(ms, 0.99)},
          {"scan_to_cmd_vel_ms_max", percentile(ms, 1.0)},
          {"coverage_m2", report.summary.coverage_m2}};
}

nlohmann::json sustained(int domain, double rate, double seconds) {
  Emulated emulated(domain, rate, true, seconds);
  emulated.thread.join();  // it ends after `seconds` of robot time
  const ros2::EmulatorStats& stats = emulated.stats;
  return {{"rate_asked", rate}, {"rate_sustained", stats.achieved_rate()}, {"robot_time_s", stats.robot_time_s}, {"images", stats.images}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx-bench-ros2: scan -> cmd_vel latency of a trial over DDS on loopback, and the emulator's sustained rate"};
  double rate = 4.0, seconds = 60.0, emulator_seconds = 30.0;
  std::vector<double> emulator_rates = {10.0, 20.0};
  int domain = 90;
  app.add_option("--rate", rate, "the trial's real-time factor (default 4)");
  app.add_option("--seconds", seconds, "the trial's robot time (default 60)");
  app.add_option("--emulator-rates", emulator_rates, "real-time factors the emulator alone is run at (default 10 20)");
  app.add_option("--emulator-seconds", emulator_seconds, "robot time of each emulator run (default 30)");
  app.add_option("--domain", domain, "the first DDS domain used (default 90)");
  CLI11_PARSE(app, argc, argv);
  if (std::getenv("CYCLONEDDS_URI") == nullptr) ::setenv("CYCLONEDDS_URI", kLoopback, 1);  // loopback unless told otherwise
  nlohmann::json out;
  out["trial"] = latency(domain, rate, seconds);
  out["emulator"] = nlohmann::json::array();
  for (std::size_t i = 0; i < emulator_rates.size(); ++i)
    out["emulator"].push_back(sustained(domain + 1 + int(i), emulator_rates[i], emulator_seconds));
  std::cout << out.dump(2) << std::endl;
  return 0;
}
