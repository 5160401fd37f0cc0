#include "vemx/ros2_host/ros2_host.hpp"

#include <spdlog/spdlog.h>

#include <cctype>
#include <cmath>

#include "vemx/common/errors.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/explorer/visual_memory.hpp"
#include "vemx/recording/view_feed.hpp"
#include "vemx/ros2_backend/ros2_robot.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace vemx::ros2_host {

namespace {

/// vemx's view of the trial on the robot's own participant (recording::ViewFeed: the map and the path once a
/// second, the frontiers, their curiosity bonus as colour, and the goal as they change, each SSIM).
class Ros2View final : public explorer::HostedView {
 public:
  explicit Ros2View(ros2::ViewPublisher& publisher) : feed_(publisher) {}
  void attach(const explorer::Trial& trial) override { feed_.attach(trial); }

  void on_event(const explorer::TrialEvent& event) override {
    try {
      feed_.on_event(event);
    } catch (const std::exception& e) {  // the view must never stop the trial
      if (!warned_) spdlog::warn("ros2: vemx's view not published: {}", e.what());
      warned_ = true;
    }
  }

 private:
  recording::ViewFeed feed_;
  bool warned_ = false;
};

bool is_label(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

std::string trimmed_namespace(std::string ns) {
  while (!ns.empty() && ns.front() == '/') ns.erase(ns.begin());
  while (!ns.empty() && ns.back() == '/') ns.pop_back();
  return ns;
}

}  // namespace

Ros2Host::Ros2Host(ros2::Ros2Config defaults) : defaults_(std::move(defaults)) {
  ros2::validate(defaults_);
  info_.kind = kRos2Robot;
  info_.capabilities = {"robot:" + std::string(kRos2Robot)};
  info_.clock = robot::ClockMode::wall;
}

void Ros2Host::check_world(const std::string& world) const {
  if (!is_label(world))
    throw InvalidArgument("world", "a ros2 trial's world is a label for the building: 1 to 64 letters, digits, '_', '-' or '.', not '" + world + "'");
}

ros2::Ros2Config Ros2Host::effective_config(const explorer::RobotTarget& target) const {
  require(target.kind == kRos2Robot, "robot", "the ros2 host drives '" + std::string(kRos2Robot) + "' robots, not '" + target.kind + "'");
  ros2::Ros2Config c = defaults_;
  static const auto settings = fields::flatten<ros2::Ros2Config>();  // built once: it is asked at every start
  for (const auto& [name, value] : target.options) {
    if (name.rfind(explorer::kRobotOptionPrefix, 0) != 0) throw InvalidArgument("options." + name, "not a robot setting (they start with 'robot.')");
    const auto* it = fields::find(settings, name.substr(std::char_traits<char>::length(explorer::kRobotOptionPrefix)));
    if (it == nullptr) throw InvalidArgument("options." + name, "no such robot setting (vemx-server --print-config lists them)");
    try {
      it->set(c, value);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument("options." + name, e.reason());
    }
    if (!it->valid(c)) throw InvalidArgument("options." + name, it->requirement);
  }
  require(target.domain_id >= -1 && target.domain_id <= 232, "robot.domain", "must be a DDS domain id in [0, 232]");
  if (target.domain_id >= 0) c.domain_id = target.domain_id;
  if (!target.ros_namespace.empty()) {
    require(fields::is_name(target.ros_namespace, false), "robot.namespace", "must be a ROS 2 namespace (letters, digits, '_' and '/')");
    c.ros_namespace = target.ros_namespace;
  }
  ros2::validate(c);
  return c;
}

void Ros2Host::check_target(const explorer::RobotTarget& target) const { effective_config(target); }

std::string Ros2Host::exclusive_robot(const explorer::TrialConfig& config) const {
  const ros2::Ros2Config c = effective_config(config.robot);
  return "ros2 domain " + std::to_string(ros2::resolve_domain_id(c.domain_id)) + " namespace /" + trimmed_namespace(c.ros_namespace);
}

explorer::HostedTrial Ros2Host::open(const explorer::TrialConfig& config, const std::optional<explorer::ModelCheckpoint>& model) {
  check_world(config.world);
  const ros2::Ros2Config c = effective_config(config.robot);
  ros2::CameraRequest camera;
  camera.enabled = model.has_value();  // the frontier explorer is blind
  if (model) {                         // the frames the model takes
    const memory::ClipShape shape = explorer::clip_shape_of(*model);
    camera.width = shape.width;
    camera.height = shape.height;
  }
  auto robot = std::make_unique<ros2::Ros2Robot>(c, camera);
  robot->wait_for_sensors();
  explorer::HostedTrial hosted;
  hosted.world = config.world;
  if (config.robot.rooms) {
    hosted.rooms = *config.robot.rooms;
    hosted.rooms_source = "rooms file";
  } else {
    hosted.rooms_source = "none: no rooms file was given, so no room is reported";
  }
  // lstm-learning measures forgetting on, and rehearses, views of the world the model was trained on.
  hosted.baseline = sim_host::baseline_clips(config, model);
  hosted.view = std::make_unique<Ros2View>(robot->view());
  hosted.robot = std::move(robot);
  return hosted;
}

}  // namespace vemx::ros2_host
