#include "vemx/sim_backend/drive.hpp"

#include <stdexcept>

namespace vemx::sim {

namespace {
CameraConfig square(int size) {
  CameraConfig camera;
  camera.width = camera.height = size;
  return camera;
}

SimConfig drive_config(std::uint64_t seed, const CameraConfig& camera) {
  SimConfig c;
  c.seed = seed;
  c.camera = camera;
  c.camera.channels = 1;
  c.camera.enabled = true;
  return c;
}

double period_of(double hz) {
  if (!(hz > 0.0 && hz <= 1000.0)) throw std::invalid_argument("hz: must be in (0, 1000]");
  return 1.0 / hz;
}
}  // namespace

DriveClips::DriveClips(const World& world, std::uint64_t seed, int size, int frames) : DriveClips(world, seed, square(size), 10.0, frames) {}

DriveClips::DriveClips(const World& world, std::uint64_t seed, const CameraConfig& camera, double hz, int frames)
    : robot_(world, drive_config(seed, camera)), tick_s_(period_of(hz)), wander_(seed, tick_s_), frames_(std::size_t(frames)) {
  if (frames < 1) throw std::invalid_argument("frames: must be at least 1");
}

std::optional<ImageClip> DriveClips::tick() {
  robot::Observation obs = robot_.observe();
  robot_.command(wander_.next(obs, robot_.limits()));
  robot_.advance(tick_s_);
  recent_.push_back(std::move(obs.image));
  if (recent_.size() > frames_) recent_.pop_front();
  if (recent_.size() < frames_) return std::nullopt;
  return ImageClip(recent_.begin(), recent_.end());
}

std::vector<ImageClip> drive_clips(const World& world, std::uint64_t seed, int count, int every_ticks, int size, int frames) {
  return drive_clips(world, seed, count, every_ticks, square(size), 10.0, frames);
}

std::vector<ImageClip> drive_clips(const World& world, std::uint64_t seed, int count, int every_ticks, const CameraConfig& camera, double hz,
                                   int frames) {
  if (count < 0) throw std::invalid_argument("count: must not be negative");
  if (every_ticks < 1) throw std::invalid_argument("every_ticks: must be at least 1");
  std::vector<ImageClip> clips;
  if (count == 0) return clips;
  DriveClips drive(world, seed, camera, hz, frames);
  for (int tick = 0; int(clips.size()) < count; ++tick) {
    std::optional<ImageClip> clip = drive.tick();
    if (clip && tick % every_ticks == 0) clips.push_back(std::move(*clip));
  }
  return clips;
}

}  // namespace vemx::sim
