// vemx-bench-ros2: a frontier trial on the emulated TurtleBot3 over DDS on loopback, as vemx-server runs one,
// timed from the wire: a passive listener (a third participant, as RViz2 would be) takes each /scan and each
// /cmd_vel. A scan's latency runs from its source timestamp (when the emulator wrote it) to the arrival at the
// listener of the first cmd_vel vemx wrote after it (by the command's source timestamp): both legs through
// DDS and vemx's tick between. The writers share this machine's clock; the listener's own wake-up only adds.
// Then the emulator alone, camera on, at the rates asked: the real-time factor it sustains. Then NavigateToPose
// on the wire: vemx's client and the emulator's Nav2 server, each on a participant of its own, the server
// giving a goal's first feedback as soon as it accepts it (as bt_navigator does on its first loop): the time
// from a goal sent to its first feedback taken, each goal cancelling the one before. Prints JSON.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <future>
#include <iostream>
#include <thread>
#include <vector>

#include "dds.hpp"
#include "messages.hpp"
#include "nav2_client.hpp"
#include "nav2_server.hpp"
#include "percentile.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/trial_request.hpp"
#include "vemx/ros2_backend/emulator.hpp"
#include "vemx/ros2_host/ros2_host.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

using namespace vemx;
using Clock = std::chrono::steady_clock;

namespace {

using bench::percentile;

constexpr const char* kLoopback =
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>";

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
  struct Command {
    dds_time_t written, arrived;
  };
  std::vector<dds_time_t> scans_written;
  std::vector<Command> commands_seen;
  std::thread listen([&] {
    const dds_entity_t waitset = dds_create_waitset(listener.id());
    dds_waitset_attach(waitset, dds_create_readcondition(scans.id(), DDS_ANY_STATE), 0);
    dds_waitset_attach(waitset, dds_create_readcondition(commands.id(), DDS_ANY_STATE), 1);
    while (listening) {
      dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(20));
      const dds_time_t now = dds_time();
      scans.take([&](const ros2::msg::LaserScan&, const dds_sample_info_t& info) { scans_written.push_back(info.source_timestamp); });
      commands.take([&](const ros2::msg::Twist&, const dds_sample_info_t& info) { commands_seen.push_back({info.source_timestamp, now}); });
    }
  });
  // The trial, resolved and run as the server's worker runs it.
  explorer::TrialRequest request{"bench", "frontier", 0, seconds / 60.0, {{"robot.use_sim_time", "true"}}, {}};
  request.robot.kind = kRos2Robot;
  request.robot.domain_id = domain;
  ros2_host::Ros2Host host;
  const explorer::TrialConfig config = explorer::resolve_trial({}, request, {}, [&](explorer::TrialConfig& c) { host.check_target(c.robot); });
  explorer::TrialReport report;
  {
    explorer::HostedRun run(host, config, std::nullopt);
    report = run.trial().run();
  }
  listening = false;
  listen.join();
  // Each scan's latency: to the arrival of the first command written after it, and before the next scan.
  std::sort(scans_written.begin(), scans_written.end());
  std::sort(commands_seen.begin(), commands_seen.end(), [](const Command& a, const Command& b) { return a.written < b.written; });
  std::vector<double> ms, in_vemx_ms;
  std::size_t c = 0;
  for (std::size_t i = 0; i < scans_written.size(); ++i) {
    while (c < commands_seen.size() && commands_seen[c].written <= scans_written[i]) ++c;
    if (c == commands_seen.size()) break;
    if (i + 1 < scans_written.size() && commands_seen[c].written >= scans_written[i + 1]) continue;
    ms.push_back(double(commands_seen[c].arrived - scans_written[i]) * 1e-6);
    in_vemx_ms.push_back(double(commands_seen[c].written - scans_written[i]) * 1e-6);
  }
  return {{"rate", rate},
          {"robot_time_s", report.summary.sim_time_s},
          {"scans", scans_written.size()},
          {"commands", commands_seen.size()},
          {"latencies", ms.size()},
          {"scan_to_cmd_vel_ms_p50", percentile(ms, 0.5)},
          {"scan_to_cmd_vel_ms_p99", percentile(ms, 0.99)},
          {"scan_to_cmd_vel_ms_max", percentile(ms, 1.0)},
          {"scan_to_cmd_vel_written_ms_p50", percentile(in_vemx_ms, 0.5)},
          {"scan_to_cmd_vel_written_ms_p99", percentile(in_vemx_ms, 0.99)},
          {"coverage_m2", report.summary.coverage_m2}};
}

nlohmann::json sustained(int domain, double rate, double seconds) {
  Emulated emulated(domain, rate, true, seconds);
  emulated.thread.join();  // it ends after `seconds` of robot time
  const ros2::EmulatorStats& stats = emulated.stats;
  return {{"rate_asked", rate}, {"rate_sustained", stats.achieved_rate()}, {"robot_time_s", stats.robot_time_s}, {"images", stats.images}};
}

nlohmann::json goal_to_feedback(int domain, int goals) {
  ros2::dds::Participant client_side(domain), server_side(domain);
  std::uint64_t refused = 0;
  ros2::Nav2Client client(
      client_side, ros2::Ros2Config{}, [&](const std::string&, const std::string&) { ++refused; }, [](const std::string&, const char*) {});
  ros2::Nav2Server server(server_side, "", "navigate_to_pose", "odom");
  std::atomic<bool> serving{true};
  std::thread serve([&] {  // the server polls every 0.2 ms
    while (serving) {
      if (const auto goal = server.serve({0, 0})) server.feedback(goal->pose, 1.0, 0, 0.0, {0, 0});
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  for (const auto until = Clock::now() + std::chrono::seconds(10); !client.missing().empty() && Clock::now() < until;)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::vector<double> ms;
  for (int i = 0; i < goals; ++i) {
    const auto sent = Clock::now();
    const std::uint64_t goal = client.send_goal({double(i % 7), 1.0, 0.0}, "odom", {0, 0});
    while (Clock::now() - sent < std::chrono::seconds(2)) {
      client.take(Clock::now());
      const robot::GoalProgress p = client.progress();
      if (p.goal == goal && p.distance_remaining_m) {
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - sent).count());
        break;
      }
    }
  }
  serving = false;
  serve.join();
  return {{"goals", goals},
          {"answered", ms.size()},
          {"refused", refused},
          {"goal_to_first_feedback_ms_p50", percentile(ms, 0.5)},
          {"goal_to_first_feedback_ms_p99", percentile(ms, 0.99)},
          {"goal_to_first_feedback_ms_max", percentile(ms, 1.0)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vemx-bench-ros2: scan -> cmd_vel latency of a trial over DDS on loopback, and the emulator's sustained rate"};
  double rate = 4.0, seconds = 60.0, emulator_seconds = 30.0;
  std::vector<double> emulator_rates = {10.0, 20.0};
  int domain = 90, goals = 200;
  app.add_option("--rate", rate, "the trial's real-time factor (default 4)");
  app.add_option("--seconds", seconds, "the trial's robot time (default 60)");
  app.add_option("--emulator-rates", emulator_rates, "real-time factors the emulator alone is run at (default 10 20)");
  app.add_option("--emulator-seconds", emulator_seconds, "robot time of each emulator run (default 30)");
  app.add_option("--domain", domain, "the first DDS domain used (default 90)");
  app.add_option("--goals", goals, "NavigateToPose goals sent (default 200)")->check(CLI::Range(1, 100000));
  app.set_version_flag("--version", "vemx-bench-ros2 " + vemx::tool::version(), "print the version and exit");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_default_logger(spdlog::stderr_color_mt("vemx-bench-ros2"));                  // stdout is the JSON
  if (std::getenv("CYCLONEDDS_URI") == nullptr) ::setenv("CYCLONEDDS_URI", kLoopback, 1);  // loopback unless told otherwise
  nlohmann::json out;
  out["trial"] = latency(domain, rate, seconds);
  out["emulator"] = nlohmann::json::array();
  for (std::size_t i = 0; i < emulator_rates.size(); ++i)
    out["emulator"].push_back(sustained(domain + 1 + int(i), emulator_rates[i], emulator_seconds));
  out["nav2"] = goal_to_feedback(domain + 1 + int(emulator_rates.size()), goals);
  std::cout << out.dump(2) << std::endl;
  return 0;
}
