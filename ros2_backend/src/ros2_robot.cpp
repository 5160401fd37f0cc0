#include "vemx/ros2_backend/ros2_robot.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

#include "dds.hpp"
#include "messages.hpp"
#include "nav2_client.hpp"
#include "tf_tree.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/common/robot_kinds.hpp"
#include "view_publisher.hpp"

namespace vemx::ros2 {

void validate(const Ros2Config& config) {
  fields::check(config);
  require(config.map_occupied_min > config.map_free_max, "map_occupied_min", "must exceed map_free_max");
}

namespace {

using SteadyClock = std::chrono::steady_clock;

double system_now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }
double seconds_between(SteadyClock::time_point a, SteadyClock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

/// What was heard (or said) on one topic.
struct TopicCount {
  std::string type;
  std::uint64_t messages = 0;
  double first_s = 0.0, last_s = 0.0;  ///< robot time of the first and latest
};

}  // namespace

struct Ros2Robot::Impl {
  Impl(Ros2Config c, CameraRequest cam)
      : config((validate(c), std::move(c))),
        camera(cam),
        participant(config.domain_id),
        scan_reader(participant, sensor_msgs_msg_dds__LaserScan__desc, topic(config.topics.scan), dds::kSensorQos),
        odom_reader(participant, nav_msgs_msg_dds__Odometry__desc, topic(config.topics.odom), dds::kSensorQos),
        tf_reader(participant, tf2_msgs_msg_dds__TFMessage__desc, dds::topic_name("", "/tf"), dds::Qos{true, false, 100}),
        tf_static_reader(participant, tf2_msgs_msg_dds__TFMessage__desc, dds::topic_name("", "/tf_static"), dds::kStaticListenerQos),
        resume_reader(participant, std_msgs_msg_dds__Bool__desc, topic(config.topics.resume), dds::kDefaultQos) {
    if (camera.enabled && config.compressed_image)
      compressed_reader.emplace(participant, sensor_msgs_msg_dds__CompressedImage__desc, topic(config.topics.compressed_image), dds::kSensorQos);
    else if (camera.enabled)
      image_reader.emplace(participant, sensor_msgs_msg_dds__Image__desc, topic(config.topics.image), dds::kSensorQos);
    if (config.map_source == MapSource::topic)
      map_reader.emplace(participant, nav_msgs_msg_dds__OccupancyGrid__desc, topic(config.topics.slam_map), dds::kLatchedQos);
    if (config.use_sim_time) clock_reader.emplace(participant, rosgraph_msgs_msg_dds__Clock__desc, dds::topic_name("", "/clock"), dds::kSensorQos);
    if (config.drive == Drive::nav2)  // Nav2 drives: no cmd_vel leaves vemx
      nav2.emplace(
          participant, config, [this](const std::string& reason, const std::string& detail) { reject(reason, detail); },
          [this](const std::string& name, const char* type) { heard_named(name, type, robot_now_s()); });
    else if (config.cmd_vel_stamped)
      twist_stamped_writer.emplace(participant, geometry_msgs_msg_dds__TwistStamped__desc, topic(config.topics.cmd_vel), dds::kDefaultQos);
    else
      twist_writer.emplace(participant, geometry_msgs_msg_dds__Twist__desc, topic(config.topics.cmd_vel), dds::kDefaultQos);
    view = std::make_unique<DdsViewPublisher>(
        participant, view_config(config),
        [this] {
      std::lock_guard lock(mutex);
      return pose_frame;
        },
        [this] { return dds::to_time(ros_now_s()); });
    // The receive thread sleeps on a waitset: a sample on any reader (or the wake-up at shutdown) wakes it.
    waitset = dds::Entity(dds::checked(dds_create_waitset(participant.id()), "dds_create_waitset"));
    wake = dds::Entity(dds::checked(dds_create_guardcondition(participant.id()), "dds_create_guardcondition"));
    dds_waitset_attach(waitset.id(), wake.id(), 0);
    for (const dds_entity_t reader : {scan_reader.id(), odom_reader.id(), tf_reader.id(), tf_static_reader.id()}) attach(reader);
    if (image_reader) attach(image_reader->id());
    if (compressed_reader) attach(compressed_reader->id());
    if (clock_reader) attach(clock_reader->id());
    if (map_reader) attach(map_reader->id());
    attach(resume_reader.id());
    if (nav2)
      for (const dds_entity_t reader : nav2->readers()) attach(reader);
    receiver = std::thread([this] { receive_loop(); });
  }

  ~Impl() {
    running = false;
    dds_set_guardcondition(wake.id(), true);
    if (receiver.joinable()) receiver.join();
  }

  void attach(dds_entity_t reader) {
    const dds_entity_t condition = dds::checked(dds_create_readcondition(reader, DDS_ANY_STATE), "dds_create_readcondition");
    dds_waitset_attach(waitset.id(), condition, 0);
  }

  std::string topic(const std::string& name) const { return dds::topic_name(config.ros_namespace, name); }
  /// vemx's view never competes with the SLAM node's map: on vemx/map when its own topic is the one read.
  static Ros2Config view_config(Ros2Config c) {
    if (c.map_source == MapSource::topic && dds::topic_name(c.ros_namespace, c.topics.map) == dds::topic_name(c.ros_namespace, c.topics.slam_map))
      c.topics.map = "vemx/map";
    return c;
  }
  /// "/scan", "/tb3_0/scan": the ROS 2 name of a DDS topic.
  static std::string ros_name(const std::string& dds_topic) { return dds_topic.substr(2); }

  // --- clocks -----------------------------------------------------------------------------------------
  /// ROS time now: the latest /clock on simulated time, else the system clock.
  double ros_now_s() const {
    if (!config.use_sim_time) return system_now_s();
    std::lock_guard lock(clock_mutex);
    return clock_s.value_or(0.0);
  }
  /// Robot time since the start: since the first /clock on simulated time, else wall time since construction.
  double robot_now_s() const {
    if (!config.use_sim_time) return seconds_between(wall_start, SteadyClock::now());
    std::lock_guard lock(clock_mutex);
    return clock_s ? *clock_s - clock_origin_s : 0.0;
  }

  // --- receiving (the receive thread) -----------------------------------------------------------------
  void receive_loop() {
    while (running) {
      dds_waitset_wait(waitset.id(), nullptr, 0, DDS_MSECS(20));  // at least 50 Hz for the watchdog
      if (clock_reader) clock_reader->take([&](const msg::Clock& m) { on_clock(m); });
      tf_static_reader.take([&](const msg::TFMessage& m) { on_tf(m, true); });
      tf_reader.take([&](const msg::TFMessage& m) { on_tf(m, false); });
      odom_reader.take([&](const msg::Odometry& m) { on_odom(m); });
      scan_reader.take([&](const msg::LaserScan& m) { on_scan(m); });
      if (image_reader) image_reader->take([&](const msg::Image& m) { on_image(m); });
      if (compressed_reader) compressed_reader->take([&](const msg::CompressedImage& m) { on_compressed_image(m); });
      resume_reader.take([&](const msg::Bool& m) { on_resume(m); });
      if (map_reader) map_reader->take([&](const msg::OccupancyGrid& m) { on_map(m); });
      if (nav2) {
        std::lock_guard lock(mutex);
        nav2->take(SteadyClock::now());
      }
      check_watchdog();
    }
  }

  /// Counts a message on `topic` (under the lock).
  void heard(const std::string& dds_topic, const char* type, double t_s) { heard_named(ros_name(dds_topic), type, t_s); }
  /// The same by the topic's (or service's) ROS 2 name.
  void heard_named(const std::string& name, const char* type, double t_s) {
    TopicCount& c = topics[name];
    c.type = type;
    if (c.messages++ == 0) c.first_s = t_s;
    c.last_s = t_s;
  }
  /// Counts an unsound message by its reason and logs it with the values that make it so (under the lock):
  /// the first of each reason, then every 100th.
  void reject(const std::string& reason, const std::string& detail = "") {
    const std::uint64_t n = ++rejected[reason];
    if (n == 1 || n % 100 == 0) spdlog::warn("ros2: dropped a message ({} so far): {}{}", n, reason, detail.empty() ? "" : " (" + detail + ")");
  }
  void reject(const std::string& topic, const Rejection& u) { reject(topic + ": " + u.reason, u.detail); }

  void on_clock(const msg::Clock& m) {
    const double t = dds::to_seconds(m.clock);
    bool jumped = false;
    {
      std::lock_guard lock(clock_mutex);
      if (clock_s && t < *clock_s) {
        jumped = true;
      } else {
        if (!clock_s) clock_origin_s = t;
        clock_s = t;
      }
    }
    std::lock_guard lock(mutex);
    last_clock_wall = SteadyClock::now();
    heard(dds::topic_name("", "/clock"), "rosgraph_msgs/msg/Clock", robot_now_s());
    if (jumped) {
      reject("clock: jumped back", "to " + std::to_string(t) + " s");
      set_fault(kClockJumpedBack, "the clock jumped backwards (a bag looping or a simulator reset)");
    }
    changed.notify_all();
  }

  void on_tf(const msg::TFMessage& m, bool is_static) {
    std::lock_guard lock(mutex);
    heard(is_static ? dds::topic_name("", "/tf_static") : dds::topic_name("", "/tf"), "tf2_msgs/msg/TFMessage", robot_now_s());
    const char* const what = is_static ? "tf_static" : "tf";
    for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
      const msg::TransformStamped& t = m.transforms._buffer[i];
      std::optional<Rejection> bad = check_finite(t.transform.translation, "transforms.translation");
      if (!bad) bad = check_quaternion(t.transform.rotation, "transforms.rotation");
      if (!bad) bad = tf.set(text_of(t.header.frame_id), text_of(t.child_frame_id), to_isometry(t.transform), is_static);
      if (bad) reject(what, *bad);
    }
  }

  void on_map(const msg::OccupancyGrid& m) {
    std::lock_guard lock(mutex);
    heard(topic(config.topics.slam_map), "nav_msgs/msg/OccupancyGrid", robot_now_s());
    std::optional<Rejection> bad = check_map(m);
    if (const std::string frame = text_of(m.header.frame_id); !bad && frame != config.frames.map)
      bad = Rejection{"header.frame_id: not '" + config.frames.map + "'", "'" + frame + "'"};
    if (bad) return reject("slam_map", *bad);
    map = std::make_shared<const robot::MapGrid>(to_map(m, config.map_free_max, config.map_occupied_min, robot_now_s()));
  }

  void on_resume(const msg::Bool& m) {
    std::lock_guard lock(mutex);
    heard(topic(config.topics.resume), "std_msgs/msg/Bool", robot_now_s());
    if (paused == !m.data) return;
    paused = !m.data;
    spdlog::info("ros2: exploration {} ({})", paused ? "paused" : "resumed", ros_name(topic(config.topics.resume)));
  }

  void on_odom(const msg::Odometry& m) {
    std::lock_guard lock(mutex);
    const double now = robot_now_s();
    heard(topic(config.topics.odom), "nav_msgs/msg/Odometry", now);
    const std::string frame = text_of(m.header.frame_id), child = text_of(m.child_frame_id);
    if (frame != config.frames.odom) return reject("odom: header.frame_id is not '" + config.frames.odom + "'", "'" + frame + "'");
    // Its pose is the child's: of no use (and in the way of the last good one) unless tf leads from the child
    // to the base. Before the robot is armed tf may still be on its way (tf_static is matched on its own), so
    // it is kept; wait_for_sensors() arms it only once a pose has come through.
    if (armed && child != config.frames.base && !tf.lookup(child, config.frames.base))
      return reject("odom: child_frame_id is not connected to '" + config.frames.base + "' by tf", "'" + child + "'");
    if (auto bad = check_quaternion(m.pose.pose.orientation, "pose.pose.orientation")) return reject("odom", *bad);
    const double v = m.twist.twist.linear.x, w = m.twist.twist.angular.z;
    if (!std::isfinite(m.pose.pose.position.x) || !std::isfinite(m.pose.pose.position.y) || !std::isfinite(v) || !std::isfinite(w))
      return reject("odom: a position or velocity is not finite", "x " + std::to_string(m.pose.pose.position.x) + ", y " +
                                                                      std::to_string(m.pose.pose.position.y) + ", v " + std::to_string(v) + ", w " +
                                                                      std::to_string(w));
    odom_from_child = to_isometry(m.pose.pose);
    odom_child = child;
    twist = {v, w};
    last_odom_robot_s = now;
    last_odom_wall = SteadyClock::now();
  }

  void on_scan(const msg::LaserScan& m) {
    std::lock_guard lock(mutex);
    const double now = robot_now_s();
    heard(topic(config.topics.scan), "sensor_msgs/msg/LaserScan", now);
    if (auto bad = check_scan(m)) return reject("scan", *bad);
    const std::string frame = text_of(m.header.frame_id);
    double yaw_offset = 0.0;
    if (frame != config.frames.base) {
      const std::optional<Eigen::Isometry3d> base_from_laser = tf.lookup(config.frames.base, frame);
      if (!base_from_laser) {
        // Before the robot is armed tf_static may still be on its way (it is matched on its own): such a scan
        // is not unsound, only early, and waits for the next one uncounted.
        if (!armed) return;
        return reject("scan: header.frame_id is not connected to '" + config.frames.base + "' by tf", "'" + frame + "'");
      }
      yaw_offset = to_pose2(*base_from_laser).yaw_rad;
    }
    scan = to_scan(m, yaw_offset, now);
    scan_pose = pose_now();  // odometry runs faster than the laser: the pose as the scan arrives
    ++scan_seq;
    last_scan_robot_s = now;
    last_scan_wall = SteadyClock::now();
    changed.notify_all();
  }

  void on_image(const msg::Image& m) {
    std::lock_guard lock(mutex);
    const double now = robot_now_s();
    heard(topic(config.topics.image), "sensor_msgs/msg/Image", now);
    if (auto bad = check_image(m)) return reject("image", *bad);
    image = to_image(m, camera.width, camera.height, camera.channels, now);
    image_new = true;
  }

  void on_compressed_image(const msg::CompressedImage& m) {
    std::lock_guard lock(mutex);
    const double now = robot_now_s();
    heard(topic(config.topics.compressed_image), "sensor_msgs/msg/CompressedImage", now);
    std::optional<robot::Image> decoded = to_image(m, camera.width, camera.height, camera.channels, now);
    if (!decoded) return reject("compressed_image: data does not decode", std::to_string(m.data._length) + " bytes as '" + text_of(m.format) + "'");
    image = std::move(decoded);
    image_new = true;
  }

  /// The robot's pose now and the frame it is in (under the lock): map -> base with SLAM, else odom ->
  /// base from tf, else odometry's own pose (composed with tf from its child frame to the base).
  std::optional<robot::Pose2> pose_now() {
    for (const std::string& root : {config.frames.map, config.frames.odom})
      if (const auto p = tf.lookup(root, config.frames.base)) {
        pose_frame = root;
        return to_pose2(*p);
      }
    if (!odom_from_child) return std::nullopt;
    Eigen::Isometry3d odom_from_base = *odom_from_child;
    if (odom_child != config.frames.base) {
      const auto child_from_base = tf.lookup(odom_child, config.frames.base);
      if (!child_from_base) return std::nullopt;
      odom_from_base = odom_from_base * *child_from_base;
    }
    pose_frame = config.frames.odom;
    return to_pose2(odom_from_base);
  }

  // --- safety -----------------------------------------------------------------------------------------
  void set_fault(const char* reason, const std::string& why) {  // under the lock
    if (fault) return;
    fault = reason;
    spdlog::error("ros2: {} on domain {} namespace '{}': {}; stopping the robot", reason, participant.domain(), config.ros_namespace, why);
    if (nav2)
      nav2->cancel_goal();
    else
      publish_twist({});
    changed.notify_all();
  }

  void check_watchdog() {
    std::lock_guard lock(mutex);
    if (!armed || fault) return;
    const auto wall = SteadyClock::now();
    const double now = robot_now_s(), limit = config.sensor_timeout_s;
    // On simulated time a stalled clock stops robot time too: then wall time since the last of anything
    // (clock included) decides, so that a dead simulator still times out.
    const bool silent = !config.use_sim_time || seconds_between(last_clock_wall, wall) > limit;
    auto stale = [&](double last_robot_s, SteadyClock::time_point last_wall) {
      return now - last_robot_s > limit || (silent && seconds_between(last_wall, wall) > limit);
    };
    if (stale(last_scan_robot_s, last_scan_wall))
      set_fault(kSensorTimeout, "no " + ros_name(topic(config.topics.scan)) + " for " + std::to_string(limit) + " s");
    else if (stale(last_odom_robot_s, last_odom_wall))
      set_fault(kSensorTimeout, "no " + ros_name(topic(config.topics.odom)) + " for " + std::to_string(limit) + " s");
  }

  void publish_twist(const robot::Twist& t) {  // under the lock
    if (nav2) return;                          // Nav2 drives
    const msg::Twist twist_msg{{t.linear_mps, 0.0, 0.0}, {0.0, 0.0, t.angular_radps}};
    static constexpr char kBaseFrame[] = "";
    if (twist_stamped_writer) {
      const msg::TwistStamped m{{dds::to_time(ros_now_s()), const_cast<char*>(config.frames.base.empty() ? kBaseFrame : config.frames.base.c_str())},
                                twist_msg};
      twist_stamped_writer->write(m);
    } else {
      twist_writer->write(twist_msg);
    }
    heard(topic(config.topics.cmd_vel), twist_stamped_writer ? "geometry_msgs/msg/TwistStamped" : "geometry_msgs/msg/Twist", robot_now_s());
  }

  const Ros2Config config;
  const CameraRequest camera;
  dds::Participant participant;
  dds::Reader<msg::LaserScan> scan_reader;
  dds::Reader<msg::Odometry> odom_reader;
  dds::Reader<msg::TFMessage> tf_reader, tf_static_reader;
  std::optional<dds::Reader<msg::Image>> image_reader;
  std::optional<dds::Reader<msg::CompressedImage>> compressed_reader;
  std::optional<dds::Reader<msg::Clock>> clock_reader;
  std::optional<dds::Reader<msg::OccupancyGrid>> map_reader;  // map_source topic
  std::optional<dds::Writer<msg::Twist>> twist_writer;
  std::optional<dds::Writer<msg::TwistStamped>> twist_stamped_writer;
  dds::Reader<msg::Bool> resume_reader;
  std::optional<Nav2Client> nav2;  // drive nav2
  std::unique_ptr<DdsViewPublisher> view;
  const SteadyClock::time_point wall_start = SteadyClock::now();

  mutable std::mutex clock_mutex;  // clock_s, clock_origin_s
  std::optional<double> clock_s;
  double clock_origin_s = 0.0;

  mutable std::mutex mutex;  // everything below
  std::condition_variable changed;
  std::optional<robot::LaserScan> scan;
  std::optional<robot::Pose2> scan_pose;
  std::uint64_t scan_seq = 0, observed_scan_seq = 0;
  std::optional<robot::Image> image;
  bool image_new = false;
  std::optional<Eigen::Isometry3d> odom_from_child;
  std::string odom_child;
  robot::Twist twist;
  TfTree tf;
  std::string pose_frame;
  robot::Pose2 last_pose;
  double last_scan_robot_s = 0.0, last_odom_robot_s = 0.0;
  SteadyClock::time_point last_scan_wall, last_odom_wall, last_clock_wall = SteadyClock::now();
  bool armed = false;
  bool paused = false;                        ///< vemx/explore/resume's last word was false
  std::shared_ptr<const robot::MapGrid> map;  ///< map_source topic: the SLAM node's latest
  std::optional<std::string> fault;
  std::map<std::string, TopicCount> topics;
  std::map<std::string, std::uint64_t> rejected;
  double last_tick_s = 0.0;  ///< robot time at the end of the last advance()

  dds::Entity waitset, wake;  // children of the participant; the read conditions are the readers' children
  std::atomic<bool> running{true};
  std::thread receiver;  // last: it starts once everything above exists
};

/// The robot's Nav2 as the explorer sees it: goals in the frame the robot's pose is in, under the robot's lock.
class Ros2Robot::Nav2Navigator final : public robot::Navigator {
 public:
  explicit Nav2Navigator(Impl& robot) : robot_(robot) {}
  std::uint64_t send_goal(const robot::Pose2& goal) override {
    std::lock_guard lock(robot_.mutex);
    if (robot_.fault) return robot_.nav2->progress().goal;  // a faulted robot takes no goal
    return robot_.nav2->send_goal(goal, robot_.pose_frame.empty() ? robot_.config.frames.odom : robot_.pose_frame, dds::to_time(robot_.ros_now_s()));
  }
  void cancel_goal() override {
    std::lock_guard lock(robot_.mutex);
    robot_.nav2->cancel_goal();
  }
  robot::GoalProgress progress() const override {
    std::lock_guard lock(robot_.mutex);
    return robot_.nav2->progress();
  }
  robot::NavigationCounts counts() const override {
    std::lock_guard lock(robot_.mutex);
    return robot_.nav2->counts();
  }

 private:
  Impl& robot_;
};

Ros2Robot::Ros2Robot(Ros2Config config, CameraRequest camera) : impl_(std::make_unique<Impl>(std::move(config), camera)) {
  if (impl_->nav2) navigator_ = std::make_unique<Nav2Navigator>(*impl_);
  if (impl_->nav2)
    spdlog::info("ros2: joined DDS domain {} (namespace '{}'), goals to the NavigateToPose action {}", impl_->participant.domain(),
                 impl_->config.ros_namespace, impl_->nav2->action_name());
  else
    spdlog::info("ros2: joined DDS domain {} (namespace '{}'), {} on {}", impl_->participant.domain(), impl_->config.ros_namespace,
                 impl_->config.cmd_vel_stamped ? "TwistStamped" : "Twist", impl_->topic(impl_->config.topics.cmd_vel));
}

Ros2Robot::~Ros2Robot() {
  try {
    std::lock_guard lock(impl_->mutex);
    if (impl_->nav2)
      impl_->nav2->cancel_goal();  // the running goal ends with the trial
    else
      impl_->publish_twist({});
  } catch (const std::exception& e) {
    spdlog::error("ros2: could not stop the robot: {}", e.what());
  }
  if (impl_->nav2) impl_->nav2->flush(std::chrono::milliseconds(500));
  if (impl_->twist_writer) impl_->twist_writer->wait_for_acks(std::chrono::milliseconds(500));
  if (impl_->twist_stamped_writer) impl_->twist_stamped_writer->wait_for_acks(std::chrono::milliseconds(500));
}

void Ros2Robot::wait_for_sensors() {
  Impl& s = *impl_;
  const auto deadline =
      SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(s.config.connect_timeout_s));
  std::unique_lock lock(s.mutex);
  auto missing = [&] {
    std::string m;
    auto add = [&](const std::string& what) {
      if (!what.empty()) m += (m.empty() ? "" : ", ") + what;
    };
    if (!s.scan) add(s.ros_name(s.topic(s.config.topics.scan)));
    if (!s.pose_now()) add(s.ros_name(s.topic(s.config.topics.odom)) + " or tf to " + s.config.frames.base);
    if (s.camera.enabled && !s.image) add(s.ros_name(s.topic(s.config.compressed_image ? s.config.topics.compressed_image : s.config.topics.image)));
    if (s.config.use_sim_time && !s.clock_s) add("/clock");
    if (s.nav2) add(s.nav2->missing());
    if (s.map_reader && !s.map) add(s.ros_name(s.topic(s.config.topics.slam_map)) + " (the SLAM map)");
    return m;
  };
  for (std::string m = missing(); !m.empty(); m = missing()) {
    if (SteadyClock::now() >= deadline)
      throw FailedPrecondition("robot: nothing heard on " + m + " within " + std::to_string(s.config.connect_timeout_s) + " s on DDS domain " +
                               std::to_string(s.participant.domain()) + " (is the robot up, on this domain, with rmw_cyclonedds_cpp?)");
    s.changed.wait_for(lock, std::chrono::milliseconds(20));
  }
  const auto wall = SteadyClock::now();
  s.last_scan_wall = s.last_odom_wall = s.last_clock_wall = wall;
  s.last_scan_robot_s = s.last_odom_robot_s = s.last_tick_s = s.robot_now_s();
  s.armed = true;
}

robot::Observation Ros2Robot::observe() {
  Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  robot::Observation obs;
  obs.stamp_s = s.robot_now_s();
  if (const auto pose = s.pose_now()) s.last_pose = *pose;
  obs.odom_pose = s.last_pose;
  obs.twist = s.twist;
  if (s.scan) obs.scan = *s.scan;
  obs.scan_pose = s.scan_pose;
  obs.map = s.map;
  s.observed_scan_seq = s.scan_seq;
  if (s.image && s.image_new) {
    obs.image = *s.image;  // each frame once: a tick without a new frame gives the memory nothing
    s.image_new = false;
  }
  return obs;
}

void Ros2Robot::command(const robot::Twist& twist) {
  Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  if (s.fault) return s.publish_twist({});
  const double v = std::isfinite(twist.linear_mps) ? std::clamp(twist.linear_mps, -s.config.max_linear_mps, s.config.max_linear_mps) : 0.0;
  const double w =
      std::isfinite(twist.angular_radps) ? std::clamp(twist.angular_radps, -s.config.max_angular_radps, s.config.max_angular_radps) : 0.0;
  s.publish_twist({v, w});
}

void Ros2Robot::advance(double period_s) {
  Impl& s = *impl_;
  std::unique_lock lock(s.mutex);
  // The next tick comes with the next scan, or a period after this one when the laser is slower than the
  // ticks: a scan never waits for the tick timer.
  const double target = s.last_tick_s + period_s;
  for (;;) {
    if (s.fault || s.robot_now_s() >= target || s.scan_seq != s.observed_scan_seq) break;
    s.changed.wait_for(lock, std::chrono::milliseconds(2));
  }
  s.last_tick_s = s.robot_now_s();  // the next tick is a period from this one
}

double Ros2Robot::now_s() const { return impl_->robot_now_s(); }

robot::MotionLimits Ros2Robot::limits() const { return impl_->config.limits(); }

std::optional<std::string> Ros2Robot::fault() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->fault;
}

robot::RobotDescription Ros2Robot::describe() const {
  const Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  robot::RobotDescription d;
  d.kind = kRos2Robot;
  d.details = {{"domain", std::to_string(s.participant.domain())},   {"namespace", s.config.ros_namespace},
               {"clock", s.config.use_sim_time ? "/clock" : "wall"}, {"pose_frame", s.pose_frame},
               {"drive", fields::name_of(kDrives, s.config.drive)},  {"map_source", fields::name_of(kMapSources, s.config.map_source)}};
  if (s.nav2)
    d.details.emplace_back("nav2_action", s.nav2->action_name());
  else
    d.details.emplace_back("cmd_vel", s.twist_stamped_writer ? "geometry_msgs/msg/TwistStamped" : "geometry_msgs/msg/Twist");
  for (const auto& [name, c] : s.topics) {
    const double span = c.last_s - c.first_s;
    d.topics.push_back({name, c.type, c.messages, c.messages > 1 && span > 0 ? double(c.messages - 1) / span : 0.0});
  }
  d.rejected = s.rejected;
  return d;
}

robot::Navigator* Ros2Robot::navigator() { return navigator_.get(); }

bool Ros2Robot::paused() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->paused;
}

ViewPublisher& Ros2Robot::view() { return *impl_->view; }
const Ros2Config& Ros2Robot::config() const { return impl_->config; }
int Ros2Robot::domain() const { return impl_->participant.domain(); }

}  // namespace vemx::ros2
