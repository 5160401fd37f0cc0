#pragma once
// A seeded exploratory drive through a world (Wander motion, a tick per camera frame, 10 Hz unless asked),
// giving at each tick the clip of the last camera frames: the episodic memory's training data, its held-out
// set and its rehearsal clips.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "vemx/robot/types.hpp"
#include "vemx/sim_backend/sim_robot.hpp"
#include "vemx/sim_backend/wander.hpp"

namespace vemx::sim {

using ImageClip = std::vector<robot::Image>;  ///< oldest frame first

class DriveClips {
 public:
  /// The drive's start pose and motion follow from `seed`; frames are size x size grey from the default camera
  /// at 10 Hz.
  DriveClips(const World& world, std::uint64_t seed, int size, int frames = 10);
  /// The same from `camera` (its width, height and geometry; grey) at `hz` frames a second, in (0, 1000].
  DriveClips(const World& world, std::uint64_t seed, const CameraConfig& camera, double hz, int frames = 10);
  /// Advances one tick; the clip ending at it once `frames` frames are in.
  std::optional<ImageClip> tick();

 private:
  SimRobot robot_;
  double tick_s_;
  Wander wander_;
  std::size_t frames_;
  std::deque<robot::Image> recent_;
};

/// `count` clips of the drive from `seed`, one every `every_ticks` ticks.
std::vector<ImageClip> drive_clips(const World& world, std::uint64_t seed, int count, int every_ticks, int size, int frames = 10);
/// The same from `camera` at `hz`.
std::vector<ImageClip> drive_clips(const World& world, std::uint64_t seed, int count, int every_ticks, const CameraConfig& camera, double hz,
                                   int frames = 10);

}  // namespace vemx::sim
