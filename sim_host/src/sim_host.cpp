#include "vemx/sim_host/sim_host.hpp"

#include <algorithm>

#include "vemx/common/errors.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/sim_backend/drive.hpp"

namespace vemx::sim_host {

namespace {
/// The model's frame width, from its architecture's reading of its hyperparameters (64 without a model): the
/// baseline drives' square frames.
int frame_size(const std::optional<explorer::ModelCheckpoint>& model) { return model ? explorer::clip_shape_of(*model).width : 64; }

std::vector<memory::Clip> grey_clips(const sim::World& world, std::uint64_t seed, int count, int size) {
  std::vector<memory::Clip> clips;
  for (const sim::ImageClip& images : sim::drive_clips(world, seed, count, kBaselineClipEveryTicks, size)) clips.push_back(memory::to_grey(images));
  return clips;
}
}  // namespace

std::vector<explorer::RoomInfo> rooms_of(const sim::World& world) {
  std::vector<explorer::RoomInfo> rooms;
  for (const sim::Room& r : world.rooms) rooms.push_back({r.id, std::string(sim::to_string(r.kind)), r.anomalous(), r.polygon});
  return rooms;
}

sim::SimConfig sim_config(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) {
  sim::SimConfig sim;
  sim.seed = config.seed;
  sim.camera.enabled = model.has_value();  // the frontier explorer is blind
  if (model) {
    const memory::ClipShape shape = explorer::clip_shape_of(*model);  // the frames the model takes
    sim.camera.width = shape.width;
    sim.camera.height = shape.height;
  }
  return sim;
}

explorer::BaselineClips baseline_clips(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) {
  if (config.condition != explorer::Condition::lstm_learning) return {};
  const int size = frame_size(model);
  if (config.memory.forgetting_clips == 0 && config.memory.rehearsal_clips == 0) return {};
  const sim::World world = sim::load_world(kBaselineWorld);
  return {grey_clips(world, kHeldOutDriveSeed, config.memory.forgetting_clips, size),
          grey_clips(world, kRehearsalDriveSeed, config.memory.rehearsal_clips, size)};
}

std::vector<memory::Clip> held_out_clips(int count, int size) { return grey_clips(sim::load_world(kBaselineWorld), kHeldOutDriveSeed, count, size); }

SimHost::SimHost(SimHostConfig config) : config_(config) {
  info_.kind = kSimRobot;
  info_.worlds = sim::shipped_world_names();
  info_.capabilities = {std::string(kSimRobot)};
  info_.clock = robot::ClockMode::lockstep;
}

void SimHost::check_world(const std::string& world) const {
  if (std::find(info_.worlds.begin(), info_.worlds.end(), world) != info_.worlds.end() || config_.allow_world_files) return;
  std::string known;
  for (const auto& name : info_.worlds) known += (known.empty() ? "" : ", ") + name;
  throw NotFound("world", "no world '" + world + "' (known: " + known + ")");
}

void SimHost::check_target(const explorer::RobotTarget& target) const {
  require(target.kind == kSimRobot, "robot", "the simulator host drives '" + std::string(kSimRobot) + "' robots, not '" + target.kind + "'");
  require(target.domain_id < 0, "robot.domain", "the simulator has no DDS domain (that is for a ros2 robot)");
  require(target.ros_namespace.empty(), "robot.namespace", "the simulator has no ROS namespace (that is for a ros2 robot)");
  require(!target.rooms, "robot.rooms", "the simulator knows its world's rooms; a rooms file is for a ros2 robot");
  if (!target.options.empty()) throw InvalidArgument("options." + target.options.begin()->first, "the simulator has no robot settings");
}

explorer::HostedTrial SimHost::open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) {
  check_world(config.world);
  sim::World world = sim::load_world(config.world);
  explorer::HostedTrial hosted;
  hosted.world = world.name;
  hosted.rooms = rooms_of(world);
  hosted.rooms_source = "world " + world.name;
  hosted.baseline = baseline_clips(config, model);
  hosted.robot = std::make_unique<sim::SimRobot>(std::move(world), sim_config(config, model));
  return hosted;
}

}  // namespace vemx::sim_host
