// vemx-sim: look at simulated worlds (render, map, drive) and measure the simulator (bench).

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "drawing.hpp"
#include "grid_navigator.hpp"
#include "scan_mapper.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/explorer/map_figure.hpp"
#include "vemx/explorer/nav2_map.hpp"
#include "vemx/explorer/rooms_file.hpp"
#include "vemx/ros2_backend/emulator.hpp"
#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_backend/wander.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace fs = std::filesystem;
using namespace vemx;

namespace {

constexpr double kTickPeriod_s = 0.1;  // the explorer's 10 Hz
using tool::UsageError;

robot::Pose2 parse_pose(const std::string& text) {
  double v[3];
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int i = 0; i < 3; ++i) {
    auto [next, ec] = std::from_chars(p, end, v[i]);
    if (ec != std::errc() || !std::isfinite(v[i])) break;
    p = next;
    if (i < 2) {
      if (p == end || *p != ',') break;
      ++p;
    } else if (p == end) {
      return {v[0], v[1], robot::normalize_angle(v[2])};
    }
  }
  throw UsageError("--pose: expected X,Y,YAW (metres, metres, radians), e.g. --pose 0,0,1.57; got '" + text + "'");
}

std::uint64_t parse_seed(const std::string& text) {
  std::uint64_t seed = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), seed);
  if (ec != std::errc() || end != text.data() + text.size()) throw UsageError("--seed: expected a non-negative integer, got '" + text + "'");
  return seed;
}

void write_png(const fs::path& path, const cv::Mat& image) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write " + path.string());
}

sim::SimConfig camera_config(int size, bool rgb) {
  sim::SimConfig config;
  config.camera.width = config.camera.height = size;
  config.camera.channels = rgb ? 3 : 1;
  return config;
}

int cmd_render(const std::string& world_name, const std::string& pose_text, int size, bool rgb, const sim::CameraConfig& geometry,
               const fs::path& out) {
  const robot::Pose2 pose = parse_pose(pose_text);
  sim::SimConfig config = camera_config(size, rgb);
  config.camera.mount_height_m = geometry.mount_height_m;
  config.camera.pitch_rad = geometry.pitch_rad;
  config.camera.sensor_aspect = geometry.sensor_aspect;
  config.start_pose = sim::sample_spawn_pose(sim::load_world(world_name), 0, config.drive.limits.radius_m);
  sim::SimRobot robot(sim::load_world(world_name), config);
  write_png(out, sim::tools::to_mat(robot.render_from(pose)));
  const sim::Room* room = robot.world().room_at({pose.x_m, pose.y_m});
  std::cout << "wrote " << out.string() << " (" << size << "x" << size << (rgb ? " RGB" : " grey") << ", pose " << pose.x_m << "," << pose.y_m << ","
            << pose.yaw_rad << ", room " << (room ? room->id : "none") << ")\n";
  return 0;
}

int cmd_map(const std::string& world_name, const fs::path& out, double px_per_m, const std::string& pgm, double resolution) {
  if (!pgm.empty() && fs::path(pgm).extension() != ".pgm")
    throw UsageError("--pgm: expected a file name ending in .pgm (its YAML is written beside it), got '" + pgm + "'");
  const sim::World world = sim::load_world(world_name);
  const sim::tools::MapCanvas canvas = sim::tools::draw_world_map(world, px_per_m);
  explorer::MapFigure figure;
  figure.map = canvas.image;
  figure.px_per_m = px_per_m;
  figure.top_left_m = {canvas.bounds.min.x, canvas.bounds.max.y};
  figure.title = world.name + " from above: x, y in metres, as --pose X,Y,YAW takes them (YAW 0 faces +x)";
  // The colours drawing.cpp draws them in.
  figure.legend = {{explorer::LegendItem::Mark::line, {40, 40, 40}, "wall", 3},
                   {explorer::LegendItem::Mark::line, {0, 160, 255}, "doorway", 2},
                   {explorer::LegendItem::Mark::patch, {235, 235, 235}, "room, tinted by kind"},
                   {explorer::LegendItem::Mark::line, {200, 160, 120}, "spawn region", 1},
                   {explorer::LegendItem::Mark::line, {60, 60, 200}, "actor's path", 1}};
  figure.grid_lines = true;
  write_png(out, explorer::draw_map_figure(figure));
  std::cout << "wrote " << out.string() << " (" << world.name << ": " << world.rooms.size() << " rooms, " << world.actors.size() << " actors)\n";
  if (!pgm.empty()) {
    const planner::OccupancyGrid grid = sim::tools::world_grid(world, canvas.bounds, resolution);
    if (fs::path(pgm).has_parent_path()) fs::create_directories(fs::path(pgm).parent_path());
    explorer::write_nav2_map(grid, pgm);
    std::cout << "wrote " << pgm << " and " << fs::path(pgm).replace_extension(".yaml").string() << " (" << grid.width << "x" << grid.height
              << " cells of " << resolution << " m, origin " << grid.origin.x << "," << grid.origin.y << ")\n";
  }
  return 0;
}

int cmd_drive(const std::string& world_name, std::uint64_t seed, double seconds, int size, bool rgb, const fs::path& out) {
  if (!(seconds > 0) || seconds > 36000) throw UsageError("--seconds: must be in (0, 36000]");
  sim::SimConfig config = camera_config(size, rgb);
  config.seed = seed;
  sim::SimRobot robot(sim::load_world(world_name), config);
  sim::Wander walk(seed);
  std::vector<robot::Pose2> path;
  std::vector<robot::Image> frames;
  std::vector<std::string> rooms;
  const int ticks = int(std::lround(seconds / kTickPeriod_s));
  const int frame_every = std::max(1, ticks / 40);  // at most ~40 frames in the strip
  for (int tick = 0; tick <= ticks; ++tick) {
    const robot::Observation obs = robot.observe();
    path.push_back(robot.true_pose());
    if (tick % frame_every == 0) frames.push_back(obs.image);
    if (const sim::Room* room = robot.current_room(); room && (rooms.empty() || rooms.back() != room->id)) rooms.push_back(room->id);
    if (tick == ticks) break;
    robot.command(walk.next(obs, robot.limits()));
    robot.advance(kTickPeriod_s);
  }
  fs::create_directories(out);
  write_png(out / "strip.png", sim::tools::frame_strip(frames, 10));
  sim::tools::MapCanvas canvas = sim::tools::draw_world_map(robot.world());
  sim::tools::draw_path(canvas, path);
  write_png(out / "trace.png", canvas.image);
  double length = 0;
  for (std::size_t i = 1; i < path.size(); ++i) length += std::hypot(path[i].x_m - path[i - 1].x_m, path[i].y_m - path[i - 1].y_m);
  nlohmann::json summary = {
      {"world", robot.world().name}, {"seed", seed},           {"sim_time_s", robot.now_s()}, {"path_length_m", length},
      {"bumps", robot.bumps()},      {"rooms_entered", rooms}, {"frames", frames.size()},     {"frame_period_s", frame_every * kTickPeriod_s}};
  std::ofstream(out / "drive.json") << summary.dump(2) << "\n";
  std::cout << "drove " << robot.now_s() << " s in " << robot.world().name << ": " << length << " m, " << robot.bumps() << " bumps, rooms entered "
            << rooms.size() << "; wrote " << (out / "strip.png").string() << " and " << (out / "trace.png").string() << "\n";
  return 0;
}

template <typename F>
double rate_hz(int count, F&& body) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < count; ++i) body(i);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return count / seconds;
}

/// Poses a random walk visits, so that sensor benchmarks look at realistic scenes.
std::vector<robot::Pose2> sample_poses(const std::string& world_name, int count) {
  sim::SimConfig config;
  config.camera.enabled = false;
  sim::SimRobot robot(sim::load_world(world_name), config);
  sim::Wander walk(7);
  std::vector<robot::Pose2> poses;
  for (int i = 0; i < count; ++i) {
    const robot::Observation obs = robot.observe();
    poses.push_back(robot.true_pose());
    robot.command(walk.next(obs, robot.limits()));
    robot.advance(kTickPeriod_s);
  }
  return poses;
}

int cmd_bench(const std::string& world_name, int ticks, bool json_only) {
  if (ticks < 10) throw UsageError("--ticks: must be at least 10");
  const std::vector<robot::Pose2> poses = sample_poses(world_name, ticks);
  nlohmann::json result = {{"world", world_name}, {"ticks", ticks}};
  for (int size : {64, 128}) {
    sim::SimRobot robot(sim::load_world(world_name), camera_config(size, false));
    robot.render_from(poses[0]);  // warm-up: shader compilation, first texture use
    result["render_fps_" + std::to_string(size)] = rate_hz(ticks * 2, [&](int i) { robot.render_from(poses[std::size_t(i) % poses.size()]); });
  }
  {
    sim::SimConfig config;
    config.camera.enabled = false;
    sim::SimRobot robot(sim::load_world(world_name), config);
    result["scan_hz"] = rate_hz(ticks, [&](int i) { robot.scan_from(poses[std::size_t(i)]); });
  }
  for (int size : {64, 128}) {
    sim::SimRobot robot(sim::load_world(world_name), camera_config(size, false));
    sim::Wander walk(11);
    robot.observe();
    result["tick_hz_" + std::to_string(size)] = rate_hz(ticks, [&](int) {
      const robot::Observation obs = robot.observe();
      robot.command(walk.next(obs, robot.limits()));
      robot.advance(kTickPeriod_s);
    });
  }
  result["real_time_factor_64"] = result["tick_hz_64"].get<double>() * kTickPeriod_s;
  if (!json_only) {
    std::cout << "vemx-sim bench (" << world_name << ", " << ticks << " ticks, one thread)\n";
    for (const char* key : {"tick_hz_64", "tick_hz_128", "render_fps_64", "render_fps_128", "scan_hz", "real_time_factor_64"})
      std::cout << "  " << key << ": " << result[key].get<double>() << "\n";
  }
  std::cout << result.dump() << std::endl;
  return 0;
}

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop = true; }

struct Ros2Options {
  double rate = 1.0, seconds = 0.0;
  int domain = -1, size = 64;
  std::string ros_namespace, pose;
  bool stamped = false, rgb = false, blind = false, json = false;
  bool nav2 = false, slam = false;
  int nav2_abort = 0;
};

int cmd_ros2(const std::string& world_name, std::uint64_t seed, const Ros2Options& o) {
  if (!(o.rate > 0) || o.rate > 1000) throw UsageError("--rate: must be in (0, 1000] (robot seconds per wall second)");
  if (o.seconds < 0) throw UsageError("--seconds: must be >= 0 (0: until SIGINT or SIGTERM)");
  if (o.nav2_abort > 0 && !o.nav2) throw UsageError("--nav2-abort: needs --nav2");
  // The robot a trial of this seed would get in lockstep (sim_host), with the camera the models take.
  sim::SimConfig config = camera_config(o.size, o.rgb);
  config.seed = seed;
  config.camera.enabled = !o.blind;
  if (!o.pose.empty()) config.start_pose = parse_pose(o.pose);
  sim::SimRobot robot(sim::load_world(world_name), config);
  ros2::EmulatorConfig emulator_config;
  emulator_config.domain_id = o.domain;
  emulator_config.ros_namespace = o.ros_namespace;
  emulator_config.rate = o.rate;
  emulator_config.cmd_vel_stamped = o.stamped;
  emulator_config.camera_forward_m = config.camera.mount_forward_m;
  emulator_config.camera_height_m = config.camera.mount_height_m;
  emulator_config.laser_height_m = config.laser.mount_height_m;
  // --nav2: Nav2's NavigateToPose, planned on the world's own grid (5 cm, as a trial's map).
  std::optional<sim::tools::GridNavigator> navigator;
  if (o.nav2) {
    sim::tools::GridNavigatorConfig nav;
    nav.abort_first_goals = o.nav2_abort;
    navigator.emplace(sim::tools::world_grid(robot.world(), robot.world().bounds, 0.05), robot.limits(), nav);
    spdlog::set_level(spdlog::level::info);  // each goal's acceptance and end, on stderr
  }
  // --slam: /map and map -> odom, the odometry drifting by errors drawn from the seed.
  std::optional<sim::tools::ScanMapper> mapper;
  if (o.slam) mapper.emplace();
  emulator_config.slam_seed = seed;
  ros2::RobotEmulator emulator(robot, emulator_config, navigator ? &*navigator : nullptr, mapper ? &*mapper : nullptr);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  const robot::Pose2 start = robot.true_pose();
  std::cerr << "vemx-sim ros2: " << robot.world().name << " seed " << seed << " as a TurtleBot3 on DDS domain " << emulator.domain()
            << (o.ros_namespace.empty() ? "" : ", namespace " + o.ros_namespace) << ", " << o.rate << "x real time, start " << start.x_m << ","
            << start.y_m << "," << start.yaw_rad << "; cmd_vel as " << (o.stamped ? "TwistStamped" : "Twist")
            << (o.nav2 ? ", serving Nav2's NavigateToPose on " + emulator_config.nav2_action : std::string())
            << (o.slam ? ", playing SLAM (/map, map -> odom)" : "") << std::endl;
  const ros2::EmulatorStats stats = emulator.run(g_stop, o.seconds > 0 ? o.seconds : std::numeric_limits<double>::infinity());
  nlohmann::json result = {{"world", robot.world().name},
                           {"seed", seed},
                           {"rate_asked", o.rate},
                           {"rate_sustained", stats.achieved_rate()},
                           {"robot_time_s", stats.robot_time_s},
                           {"wall_time_s", stats.wall_time_s},
                           {"scans", stats.scans},
                           {"images", stats.images},
                           {"commands", stats.commands},
                           {"bumps", robot.bumps()}};
  if (o.slam) result["slam"] = {{"maps", stats.maps}, {"odom_error_m", stats.odom_error_m}};
  if (o.nav2)
    result["nav2"] = {{"goals", stats.goals},           {"rejected", stats.goals_rejected}, {"succeeded", stats.goals_succeeded},
                      {"aborted", stats.goals_aborted}, {"canceled", stats.goals_canceled}, {"preempted", stats.goals_preempted},
                      {"feedback", stats.feedback}};
  if (!o.json)
    std::cerr << "vemx-sim ros2: " << stats.robot_time_s << " s of robot time in " << stats.wall_time_s << " s (" << stats.achieved_rate() << "x), "
              << stats.scans << " scans, " << stats.images << " images, " << stats.commands << " commands heard" << std::endl;
  std::cout << result.dump() << std::endl;
  return 0;
}

int cmd_rooms(const std::string& world_name, const std::string& out) {
  const sim::World world = sim::load_world(world_name);
  const std::string text = explorer::rooms_file(sim_host::rooms_of(world));
  if (out == "-") {
    std::cout << text;
    return 0;
  }
  const fs::path path(out);
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream file(path);
  file << "# the rooms of " << world.name << ", in its frame (the emulator's odom frame), metres\n" << text;
  if (!file) throw std::runtime_error("cannot write " + out);
  std::cout << "wrote " << out << " (" << world.rooms.size() << " rooms of " << world.name << ")\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("vemx-sim"));  // stdout carries the tools' results (ros2's JSON)
  spdlog::set_level(spdlog::level::warn);
  CLI::App app{"vemx-sim: render, map and drive the simulated worlds, and benchmark the simulator"};
  app.require_subcommand(1);
  std::string shipped;  // from the embedded list: a world added to sim_backend/worlds/ is named too
  for (const std::string& name : sim::shipped_world_names()) shipped += (shipped.empty() ? "" : ", ") + name;
  const std::string world_help = "a shipped world (" + shipped + ") or the path of a world file";

  std::string world = "eight_rooms", pose_text, out;
  int size = 64, ticks = 1000;
  bool rgb = false, json_only = false;
  std::string seed_text = "0";
  double seconds = 60.0, px_per_m = 40.0;
  auto size_check = CLI::Range(8, 4096);

  auto* render = app.add_subcommand("render", "render one camera frame from a pose");
  render->add_option("--world", world, world_help)->required();
  render->add_option("--pose", pose_text, "X,Y,YAW in metres and radians")->required();
  render->add_option("--size", size, "square image size in pixels (default 64)")->check(size_check);
  render->add_flag("--rgb", rgb, "colour instead of grey");
  sim::CameraConfig geometry;
  render->add_option("--camera-height", geometry.mount_height_m, "camera height above the floor, m (default 0.1)")->check(CLI::Range(0.02, 2.0));
  render->add_option("--camera-pitch", geometry.pitch_rad, "camera tilt below the horizon, rad (default 0)")->check(CLI::Range(-1.0, 1.0));
  render->add_option("--camera-aspect", geometry.sensor_aspect, "the sensor's width over height, squashed into the square (default 0: square)")
      ->check(CLI::Range(0.0, 4.0));
  render->add_option("--out", out, "PNG file to write")->required();

  auto* map = app.add_subcommand("map", "draw the world from above, rooms labelled with id and kind");
  map->add_option("--world", world, world_help)->required();
  map->add_option("--out", out, "PNG file to write")->required();
  map->add_option("--px-per-m", px_per_m, "resolution (default 40)")->check(CLI::Range(5.0, 400.0));
  std::string pgm;
  double pgm_resolution = 0.05;
  map->add_option("--pgm", pgm,
                  "also write the world as Nav2's map_saver writes a map: this PGM (walls and objects occupied, what the robot can reach free, "
                  "the rest unknown) and its YAML beside it");
  map->add_option("--resolution", pgm_resolution, "metres per PGM cell (default 0.05, a trial's grid)")->check(CLI::Range(0.01, 1.0));

  auto* drive = app.add_subcommand("drive", "a seeded random-walk drive: writes strip.png, trace.png and drive.json");
  drive->add_option("--world", world, world_help)->required();
  drive->add_option("--seed", seed_text, "non-negative integer seed (start pose, walk)");
  drive->add_option("--seconds", seconds, "robot time to drive (default 60)");
  drive->add_option("--size", size, "camera image size (default 64)")->check(size_check);
  drive->add_flag("--rgb", rgb, "colour frames");
  drive->add_option("--out", out, "output directory")->required();

  auto* bench = app.add_subcommand("bench", "measure tick, render and scan rates on one core");
  bench->add_option("--world", world, world_help);
  bench->add_option("--ticks", ticks, "ticks per measurement (default 1000)");
  bench->add_flag("--json", json_only, "print only the JSON object");

  Ros2Options ros2_options;
  auto* ros2 = app.add_subcommand("ros2", "publish the simulated TurtleBot3 over ROS 2 DDS as a real one would, obeying cmd_vel");
  ros2->add_option("--world", world, world_help)->required();
  ros2->add_option("--seed", seed_text, "the seed of the trial to rehearse (start pose, noise)");
  ros2->add_option("--pose", ros2_options.pose, "start at X,Y,YAW (metres, radians) instead of the seed's spawn pose");
  ros2->add_option("--rate", ros2_options.rate, "robot seconds per wall second; /clock follows (default 1)");
  ros2->add_option("--domain", ros2_options.domain, "DDS domain (default: ROS_DOMAIN_ID, else 0)")->check(CLI::Range(0, 232));
  ros2->add_option("--namespace", ros2_options.ros_namespace, "ROS 2 namespace of the robot's topics");
  ros2->add_flag("--stamped", ros2_options.stamped, "listen for TwistStamped on cmd_vel (Jazzy) instead of Twist");
  ros2->add_option("--seconds", ros2_options.seconds, "stop after this much robot time (default: at SIGINT or SIGTERM)");
  ros2->add_option("--size", ros2_options.size, "camera image size (default 64, the models' input)")->check(size_check);
  ros2->add_flag("--rgb", ros2_options.rgb, "rgb8 frames instead of mono8");
  ros2->add_flag("--blind", ros2_options.blind, "no camera");
  ros2->add_flag("--json", ros2_options.json, "print only the JSON summary");
  ros2->add_flag("--nav2", ros2_options.nav2, "play Nav2 too: serve the NavigateToPose action (navigate_to_pose), planning on the world's own grid");
  ros2->add_option("--nav2-abort", ros2_options.nav2_abort, "with --nav2: abort the first N goals after a second of driving (tests, rehearsals)")
      ->check(CLI::Range(0, 1000000));
  ros2->add_flag("--slam", ros2_options.slam,
                 "play SLAM too: odometry drifts (errors drawn from the seed), map -> odom on /tf corrects it, /map once a second");

  auto* rooms = app.add_subcommand("rooms", "write a world's rooms as a rooms file (YAML) for trials on a ROS 2 robot");
  rooms->add_option("--world", world, world_help)->required();
  rooms->add_option("--out", out, "YAML file to write, or - for standard output")->required();

  return tool::run(
      "vemx-sim", app, argc, argv,
      [&] {
    if (render->parsed()) return cmd_render(world, pose_text, size, rgb, geometry, out);
    if (map->parsed()) return cmd_map(world, out, px_per_m, pgm, pgm_resolution);
    if (drive->parsed()) return cmd_drive(world, parse_seed(seed_text), seconds, size, rgb, out);
    if (bench->parsed()) return cmd_bench(world, ticks, json_only);
    if (ros2->parsed()) return cmd_ros2(world, parse_seed(seed_text), ros2_options);
    if (rooms->parsed()) return cmd_rooms(world, out);
    return tool::kExitFailure;
      },
      {tool::exit_rule<sim::WorldError>(tool::kExitUsage)});
}
