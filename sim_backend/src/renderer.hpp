#pragma once
// Headless camera: EGL (a GPU device when one exists, otherwise Mesa's surfaceless llvmpipe) and an
// OpenGL 3.3 core framebuffer object. One renderer per robot; each owns its GL context.

#include <memory>
#include <stdexcept>

#include "vemx/robot/types.hpp"
#include "vemx/sim_backend/config.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim {

/// EGL or OpenGL is unusable; the message names the Debian packages that provide it.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Renderer {
 public:
  Renderer(const World& world, const CameraConfig& camera, std::uint64_t seed);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Places actor `actor` for the next frames; `lift_m` raises it (a person's gait bob).
  void set_actor_pose(std::size_t actor, Vec2 position, double yaw_rad, double lift_m);
  /// Renders what a camera on a robot at `robot_pose` sees; advances the noisy-TV frame.
  void render(const robot::Pose2& robot_pose, robot::Image& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vemx::sim
