#include "vemx/sim/drive.hpp"

#include <stdexcept>

namespace vemx::sim {

namespace {
SimConfig drive_config(std::uint64_t seed, int size) {
  SimConfig c;
  c.seed = seed;
  c.camera.width = c.camera.height = size;
  return c;
}
}  // namespace

DriveClips::DriveClips(const World& world, std::uint64_t seed, int size, int frames)
    : robot_(world, drive_config(seed, size)), wander_(seed), frames_(std::size_t(frames)) {
  if (frames < 1) throw std::invalid_argument("frames: must be at least 1");
}

std::optional<ImageClip> DriveClips::tick() {
  robot::Observation obs = robot_.observe();
  robot_.command(wander_.next(obs, robot_.limits()));
  robot_.advance(0.1);
  recent_.push_back(std::move(obs.image));
  if (recent_.size() > frames_) recent_.pop_front();
  if (recent_.size() < frames_) return std::nullopt;
  return ImageClip(recent_.begin(), recent_.end());
}

std::vector<ImageClip> drive_clips(const World& world, std::uint64_t seed, int count, int every_ticks, int size, int frames) {
  if (count < 0) throw std::invalid_argument("count: must not be negative");
  if (every_ticks < 1) throw std::invalid_argument("every_ticks: must be at least 1");
  std::vector<ImageClip> clips;
  if (count == 0) return clips;
  DriveClips drive(world, seed, size, frames);
  for (int tick = 0; int(clips.size()) < count; ++tick) {
    std::optional<ImageClip> clip = drive.tick();
    if (clip && tick % every_ticks == 0) clips.push_back(std::move(*clip));
  }
  return clips;
}

}  // namespace vemx::sim
