// vemx-server: the long-running exploration service (proto/PROTOCOL.md is its protocol).
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <csignal>
#include <iostream>
#include <thread>

#include "service_notify.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/server/server.hpp"

using namespace vemx;

int main(int argc, char** argv) {
  CLI::App app{
      "vemx-server: hosts trials on the simulator or a ROS 2 robot, the episodic memory's models and their reports, over the vemx binary protocol"};
  std::string listen, data, config_file, token_file, log_level = "info";
  int workers = -1;
  bool print_config = false;
  app.add_option("--listen", listen, "HOST:PORT to listen on (default 127.0.0.1:7878; a non-loopback host needs --token-file and TLS)");
  app.add_option("--data", data, "data directory: trials.sqlite, reports and the model store (default ./vemx-data)");
  std::string worlds_dir;
  app.add_option("--worlds-dir", worlds_dir, "folder of world files trials may name beside the shipped worlds, NAME.yaml each (default DATA/worlds)");
  app.add_option("--config", config_file, "YAML config; flags override it (--print-config shows every field)");
  app.add_option("--token-file", token_file, "private file (chmod 600) whose first line is the token mutating operations need");
  std::string tls_cert, tls_key;
  bool insecure = false;
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain: the port then speaks TLS only (needs --tls-key)");
  app.add_option("--tls-key", tls_key, "PEM private key of --tls-cert, private (chmod 600)");
  app.add_flag("--insecure", insecure, "allow a non-loopback --listen without TLS (the token then crosses the network in clear)");
  app.add_option("--workers", workers, "trial worker threads (default: one per core)")->check(CLI::Range(0, 256));
  std::vector<std::string> robots, robot_kinds;
  for (const RobotKindSpec& kind : kRobotKinds) robot_kinds.emplace_back(kind.name);
  app.add_option("--robots", robots, "the robots it may drive: " + robot_kind_names() + " (default sim; e.g. --robots sim,ros2)")
      ->delimiter(',')
      ->check(CLI::IsMember(robot_kinds));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.add_flag("--print-config", print_config, "print the effective config as YAML and exit");
  app.footer(
      "Exit codes: 0 stopped cleanly, 2 bad usage or config (a world file refused included), 1 could not start (port taken, data directory unusable "
      "or in use by another vemx-server).");
  return tool::run(
      "vemx-server", app, argc, argv,
      [&] {
    spdlog::set_level(spdlog::level::from_str(log_level));

    server::ServerConfig config;
    if (!config_file.empty()) config = server::load_server_config(config_file);
    if (!listen.empty()) server::set_listen(config, listen, "--listen");
    if (!data.empty()) config.data_dir = data;
    if (!worlds_dir.empty()) config.worlds_dir = worlds_dir;
    if (!token_file.empty()) config.token_file = token_file;
    if (!tls_cert.empty()) config.tls_cert_file = tls_cert;
    if (!tls_key.empty()) config.tls_key_file = tls_key;
    if (insecure) config.insecure = true;
    if (workers >= 0) config.workers = workers;
    if (!robots.empty()) config.robots = robots;
    server::validate(config);
    if (print_config) {
      std::cout << server::to_yaml(config);
      return tool::kExitOk;
    }

    // SIGINT/SIGTERM are taken by a waiting thread (blocked in every thread before any starts), which stops
    // the server cleanly.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    spdlog::info("vemx-server {}", tool::version());
    server::Server server(config);  // listening from here on: connections wait in the backlog until run()
    notify_service_manager("READY=1\nSTATUS=listening on " + config.listen_host + ":" + std::to_string(server.port()));
    std::thread waiter([&] {
      int signal = 0;
      sigwait(&signals, &signal);
      if (signal == SIGINT || signal == SIGTERM) spdlog::info("signal {}: shutting down", signal == SIGINT ? "SIGINT" : "SIGTERM");
      notify_service_manager("STOPPING=1");
      server.stop();
    });
    server.run();
    // run() also returns when stop() was not asked for by a signal: wake the waiter then.
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
    spdlog::info("stopped");
    return tool::kExitOk;
      },
      {tool::exit_rule<server::ConfigError>(tool::kExitUsage)});
}
