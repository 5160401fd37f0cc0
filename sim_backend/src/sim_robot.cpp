#include "vemx/sim_backend/sim_robot.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "actor_motion.hpp"
#include "geometry.hpp"
#include "physics.hpp"
#include "random.hpp"
#include "renderer.hpp"
#include "vemx/common/robot_kinds.hpp"

namespace vemx::sim {

namespace {

enum Stream : std::uint64_t { kSpawnStream = 1, kLaserStream = 2, kOdometryStream = 3, kCameraStream = 4 };

double approach(double current, double target, double max_change) { return current + std::clamp(target - current, -max_change, max_change); }

/// Exact unicycle motion over dt at constant (v, w).
robot::Pose2 integrate(const robot::Pose2& p, double v, double w, double dt) {
  robot::Pose2 q = p;
  if (std::abs(w) < 1e-9) {
    q.x_m += v * dt * std::cos(p.yaw_rad);
    q.y_m += v * dt * std::sin(p.yaw_rad);
  } else {
    const double yaw1 = p.yaw_rad + w * dt;
    q.x_m += v / w * (std::sin(yaw1) - std::sin(p.yaw_rad));
    q.y_m -= v / w * (std::cos(yaw1) - std::cos(p.yaw_rad));
    q.yaw_rad = yaw1;
  }
  q.yaw_rad = robot::normalize_angle(q.yaw_rad);
  return q;
}

void require(bool ok, const char* field, const char* reason) {
  if (!ok) throw ConfigError(field, reason);
}

}  // namespace

void validate(const SimConfig& c) {
  require(c.camera.width >= 8 && c.camera.width <= 4096, "camera.width", "must be between 8 and 4096 pixels");
  require(c.camera.height >= 8 && c.camera.height <= 4096, "camera.height", "must be between 8 and 4096 pixels");
  require(c.camera.channels == 1 || c.camera.channels == 3, "camera.channels", "must be 1 (grey) or 3 (RGB)");
  require(c.camera.hfov_rad > 0.0 && c.camera.hfov_rad < std::numbers::pi, "camera.hfov_rad", "must be in (0, pi)");
  require(c.camera.near_m > 0.0 && c.camera.far_m > c.camera.near_m, "camera.near_m", "need 0 < near_m < far_m");
  require(std::abs(c.camera.pitch_rad) < 1.5, "camera.pitch_rad", "must be in (-1.5, 1.5) rad");
  require(c.camera.sensor_aspect == 0.0 || (c.camera.sensor_aspect >= 0.25 && c.camera.sensor_aspect <= 4.0), "camera.sensor_aspect",
          "must be 0 (the frame's own) or in [0.25, 4]");
  require(c.laser.beams >= 1 && c.laser.beams <= 100000, "laser.beams", "must be between 1 and 100000");
  require(c.laser.range_min_m >= 0.0 && c.laser.range_max_m > c.laser.range_min_m, "laser.range_max_m", "need 0 <= range_min_m < range_max_m");
  require(c.laser.noise_stddev_m >= 0.0, "laser.noise_stddev_m", "must not be negative");
  require(c.odometry.linear_drift_stddev >= 0.0, "odometry.linear_drift_stddev", "must not be negative");
  require(c.odometry.angular_drift_stddev >= 0.0, "odometry.angular_drift_stddev", "must not be negative");
  const auto& d = c.drive;
  require(d.limits.max_linear_mps > 0.0 && d.limits.max_linear_mps <= d.hardware_max_linear_mps, "drive.limits.max_linear_mps",
          "must be positive and at most the hardware's 0.22 m/s");
  require(d.limits.max_angular_radps > 0.0 && d.limits.max_angular_radps <= d.hardware_max_angular_radps, "drive.limits.max_angular_radps",
          "must be positive and at most the hardware's 2.84 rad/s");
  require(d.limits.max_linear_accel_mps2 > 0.0, "drive.limits.max_linear_accel_mps2", "must be positive");
  require(d.limits.max_angular_accel_radps2 > 0.0, "drive.limits.max_angular_accel_radps2", "must be positive");
  require(d.limits.radius_m > 0.0, "drive.limits.radius_m", "must be positive");
  require(d.physics_rate_hz >= 10.0 && d.physics_rate_hz <= 10000.0, "drive.physics_rate_hz", "must be between 10 and 10000");
}

robot::Pose2 sample_spawn_pose(const World& world, std::uint64_t seed, double robot_radius_m) {
  Rng rng(mix_seed(seed, kSpawnStream));
  Bounds box{{1e300, 1e300}, {-1e300, -1e300}};
  for (const Vec2& v : world.spawn_polygon) {
    box.min = {std::min(box.min.x, v.x), std::min(box.min.y, v.y)};
    box.max = {std::max(box.max.x, v.x), std::max(box.max.y, v.y)};
  }
  Physics physics(world, robot_radius_m, 0.192);
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const robot::Pose2 pose{uniform(rng, box.min.x, box.max.x), uniform(rng, box.min.y, box.max.y),
                            uniform(rng, -std::numbers::pi, std::numbers::pi)};
    if (point_in_polygon({pose.x_m, pose.y_m}, world.spawn_polygon) && !physics.robot_collides(pose)) return pose;
  }
  throw WorldError(world.source, 0, "spawn region has no collision-free pose for the robot");
}

struct SimRobot::Impl {
  World world;
  SimConfig config;
  Physics physics;
  std::unique_ptr<Renderer> renderer;
  std::vector<ActorState> actors;
  Rng laser_rng, odometry_rng;

  double time_s = 0.0;
  std::uint64_t substeps = 0;
  robot::Pose2 pose, odom_pose;
  robot::Twist commanded, velocity;
  std::uint32_t bumps = 0;
  bool in_contact = false;

  // observe() at the same instant returns the same readings without drawing new noise.
  bool cache_valid = false;
  robot::Observation cached;

  Impl(World w, SimConfig c)
      : world(std::move(w)),
        config(c),
        physics(world, c.drive.limits.radius_m, c.drive.robot_height_m),
        laser_rng(mix_seed(c.seed, kLaserStream)),
        odometry_rng(mix_seed(c.seed, kOdometryStream)) {
    for (std::size_t i = 0; i < world.actors.size(); ++i) {
      actors.push_back(initial_state(world.actors[i]));
      physics.set_actor_pose(i, actors[i].position, actors[i].yaw_rad(world.actors[i]));
    }
    if (config.camera.enabled) {
      renderer = std::make_unique<Renderer>(world, config.camera, mix_seed(c.seed, kCameraStream));
      sync_renderer();
    }
    pose = config.start_pose ? *config.start_pose : sample_spawn_pose(world, c.seed, c.drive.limits.radius_m);
    if (physics.robot_collides(pose)) throw ConfigError("start_pose", "the robot would stand inside an obstacle there");
    odom_pose = pose;
  }

  void sync_renderer() {
    if (!renderer) return;
    for (std::size_t i = 0; i < actors.size(); ++i) {
      const Actor& a = world.actors[i];
      renderer->set_actor_pose(i, actors[i].position, actors[i].yaw_rad(a), actors[i].lift_m(a));
    }
  }

  void step_actors(double dt) {
    for (std::size_t i = 0; i < actors.size(); ++i) {
      const Actor& actor = world.actors[i];
      const ActorState next = step_actor(actor, actors[i], dt);
      // An actor waits rather than walk into the robot.
      if (physics.actor_hits_robot(i, next.position, next.yaw_rad(actor), pose)) continue;
      actors[i] = next;
      physics.set_actor_pose(i, next.position, next.yaw_rad(actor));
    }
  }

  void step_robot(double dt) {
    const auto& lim = config.drive.limits;
    const double v_target = std::clamp(commanded.linear_mps, -lim.max_linear_mps, lim.max_linear_mps);
    const double w_target = std::clamp(commanded.angular_radps, -lim.max_angular_radps, lim.max_angular_radps);
    velocity.linear_mps = approach(velocity.linear_mps, v_target, lim.max_linear_accel_mps2 * dt);
    velocity.angular_radps = approach(velocity.angular_radps, w_target, lim.max_angular_accel_radps2 * dt);
    if (velocity.linear_mps == 0.0 && velocity.angular_radps == 0.0) return;

    const robot::Pose2 next = integrate(pose, velocity.linear_mps, velocity.angular_radps, dt);
    if (physics.robot_collides(next)) {
      // A collision stops the robot where it was; pressing on against the same obstacle is one bump.
      velocity = {};
      if (!in_contact) ++bumps;
      in_contact = true;
      return;
    }
    if (velocity.linear_mps != 0.0) in_contact = false;
    pose = next;

    double v = velocity.linear_mps, w = velocity.angular_radps;
    if (config.odometry.linear_drift_stddev > 0.0) v *= 1.0 + config.odometry.linear_drift_stddev * standard_normal(odometry_rng);
    if (config.odometry.angular_drift_stddev > 0.0) w *= 1.0 + config.odometry.angular_drift_stddev * standard_normal(odometry_rng);
    odom_pose = integrate(odom_pose, v, w, dt);
  }

  robot::LaserScan scan(const robot::Pose2& from) {
    const LaserConfig& cfg = config.laser;
    robot::LaserScan scan;
    scan.stamp_s = time_s;
    scan.angle_min_rad = 0.0;
    scan.angle_increment_rad = 2.0 * std::numbers::pi / cfg.beams;
    scan.range_min_m = cfg.range_min_m;
    scan.range_max_m = cfg.range_max_m;
    scan.ranges_m.resize(std::size_t(cfg.beams));
    const std::array<double, 3> origin{from.x_m, from.y_m, cfg.mount_height_m};
    for (int i = 0; i < cfg.beams; ++i) {
      double range = physics.cast_ray(origin, from.yaw_rad + scan.angle_of(std::size_t(i)), cfg.range_max_m);
      if (range < 0.0) {
        scan.ranges_m[std::size_t(i)] = robot::LaserScan::no_return;
        continue;
      }
      if (cfg.noise_stddev_m > 0.0) range = std::clamp(range + cfg.noise_stddev_m * standard_normal(laser_rng), 0.0, cfg.range_max_m);
      // REP 117: -inf for an object too close to measure.
      scan.ranges_m[std::size_t(i)] = range < cfg.range_min_m ? -std::numeric_limits<float>::infinity() : float(range);
    }
    return scan;
  }
};

SimRobot::SimRobot(World world, SimConfig config) {
  validate(config);
  impl_ = std::make_unique<Impl>(std::move(world), config);
}

SimRobot::~SimRobot() = default;

robot::Observation SimRobot::observe() {
  Impl& s = *impl_;
  if (!s.cache_valid) {
    robot::Observation& o = s.cached;
    o.stamp_s = s.time_s;
    o.odom_pose = s.odom_pose;
    o.twist = s.velocity;
    o.bumps = s.bumps;
    o.scan = s.scan(s.pose);
    if (s.renderer) {
      s.renderer->render(s.pose, o.image);
      o.image.stamp_s = s.time_s;
    }
    s.cache_valid = true;
  }
  return s.cached;
}

void SimRobot::command(const robot::Twist& twist) {
  if (!std::isfinite(twist.linear_mps) || !std::isfinite(twist.angular_radps)) throw ConfigError("twist", "must be finite");
  impl_->commanded = twist;
}

void SimRobot::advance(double period_s) {
  if (!(period_s >= 0.0) || !std::isfinite(period_s)) throw ConfigError("period_s", "must be a finite, non-negative number");
  Impl& s = *impl_;
  const double dt = 1.0 / s.config.drive.physics_rate_hz;
  // The clock moves by the period asked for; the physics by whole substeps up to it, so a period shorter
  // than a substep (a trial's tick_hz above physics_rate_hz) or not a multiple of one moves the robot on the
  // ticks that complete a substep, never more than one substep behind the clock. Substeps are counted, not
  // accumulated in floating point, and the clock takes the substeps' time whenever it lands on one, so it
  // never drifts.
  const double end = s.time_s + period_s;
  while (double(s.substeps + 1) * dt <= end + 1e-9) {
    s.step_actors(dt);
    s.step_robot(dt);
    ++s.substeps;
  }
  const double stepped = double(s.substeps) * dt;
  s.time_s = std::abs(end - stepped) <= 1e-9 ? stepped : end;
  s.sync_renderer();
  s.cache_valid = false;
}

double SimRobot::now_s() const { return impl_->time_s; }
robot::MotionLimits SimRobot::limits() const { return impl_->config.drive.limits; }

robot::RobotDescription SimRobot::describe() const {
  robot::RobotDescription d;
  d.kind = kSimRobot;
  d.details = {{"world", impl_->world.name}, {"seed", std::to_string(impl_->config.seed)}};
  return d;
}
robot::Pose2 SimRobot::true_pose() const { return impl_->pose; }
std::uint32_t SimRobot::bumps() const { return impl_->bumps; }
const World& SimRobot::world() const { return impl_->world; }
const SimConfig& SimRobot::config() const { return impl_->config; }
const Room* SimRobot::current_room() const { return impl_->world.room_at({impl_->pose.x_m, impl_->pose.y_m}); }

bool SimRobot::teleport(const robot::Pose2& pose) {
  if (impl_->physics.robot_collides(pose)) return false;
  impl_->pose = impl_->odom_pose = pose;
  impl_->velocity = {};
  impl_->cache_valid = false;
  return true;
}

robot::LaserScan SimRobot::scan_from(const robot::Pose2& pose) { return impl_->scan(pose); }

robot::Image SimRobot::render_from(const robot::Pose2& pose) {
  if (!impl_->renderer) throw ConfigError("camera.enabled", "the camera is switched off in this configuration");
  robot::Image image;
  impl_->renderer->render(pose, image);
  image.stamp_s = impl_->time_s;
  return image;
}

}  // namespace vemx::sim
