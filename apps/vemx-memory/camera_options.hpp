#pragma once
// The simulated camera a memory is trained and measured with (vemx-train, vemx-memory rooms and threshold):
// its rate, height, tilt and sensor shape. The defaults are vemx's camera (10 Hz, level, 0.1 m up, square);
// the paper's code's robot has 30 Hz, 0.15 m, 0.174 rad down and a 4:3 sensor resized to a square.

#include <algorithm>
#include <cmath>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "vemx/sim_backend/config.hpp"

namespace vemx::memory::tools {

struct CameraOptions {
  double hz = 10.0;
  double height_m = sim::CameraConfig{}.mount_height_m;
  double pitch_rad = 0.0;
  double sensor_aspect = 0.0;

  void add_to(CLI::App& app) {
    app.add_option("--camera-hz", hz, "camera frames (and drive ticks) a second (default 10; the paper's code 30)")->check(CLI::Range(1.0, 100.0));
    app.add_option("--camera-height", height_m, "camera height above the floor, m (default 0.1; the paper's code 0.15)")
        ->check(CLI::Range(0.02, 2.0));
    app.add_option("--camera-pitch", pitch_rad, "camera tilt below the horizon, rad (default 0; the paper's code 0.174)")
        ->check(CLI::Range(-1.0, 1.0));
    app.add_option("--camera-aspect", sensor_aspect,
                   "the sensor's width over height, squashed into the square frame (default 0: square; the paper's code 1.3333, 320x240)")
        ->check(CLI::Range(0.0, 4.0));
  }
  /// The camera of `size` x `size` grey frames.
  sim::CameraConfig camera(int size) const {
    sim::CameraConfig c;
    c.width = c.height = size;
    c.mount_height_m = height_m;
    c.pitch_rad = pitch_rad;
    c.sensor_aspect = sensor_aspect;
    return c;
  }
  /// Drive ticks (camera frames) in `seconds`, at least 1: a clip each 2.5 s is 25 ticks at 10 Hz.
  int ticks(double seconds) const { return std::max(1, int(std::lround(seconds * hz))); }
  bool is_default() const { return to_json() == CameraOptions{}.to_json(); }
  /// The option of the first setting away from its default ("--camera-pitch"), or "" when none is.
  std::string changed_option() const {
    const CameraOptions d;
    if (hz != d.hz) return "--camera-hz";
    if (height_m != d.height_m) return "--camera-height";
    if (pitch_rad != d.pitch_rad) return "--camera-pitch";
    if (sensor_aspect != d.sensor_aspect) return "--camera-aspect";
    return "";
  }
  nlohmann::json to_json() const { return {{"hz", hz}, {"height_m", height_m}, {"pitch_rad", pitch_rad}, {"sensor_aspect", sensor_aspect}}; }
  std::string describe() const {
    char text[160];
    std::snprintf(text, sizeof text, "camera %g Hz, %g m high, pitched %g rad, sensor aspect %s", hz, height_m, pitch_rad,
                  sensor_aspect > 0 ? std::to_string(sensor_aspect).substr(0, 5).c_str() : "square");
    return text;
  }
};

}  // namespace vemx::memory::tools
