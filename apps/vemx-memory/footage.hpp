#pragma once
// Real footage for the memory tools (vemx-memory eval, vemx-train): a video file's frames (OpenCV) or a bag's
// camera topic (an MCAP of ROS 2 messages: ros2 bag's, or a vemx recording), each frame grey and resized to
// the model's input with area interpolation, as a live camera's frames are converted (ros2_backend).

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "vemx/common/errors.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/memory/ssim.hpp"
#include "vemx/ros2_backend/bag.hpp"

namespace vemx::memory::tools {

/// A frame as the memory sees it: grey (from BGR or BGRA), size x size by area interpolation, in [0, 1].
inline GreyImage to_model_frame(const cv::Mat& m, int size) {
  cv::Mat grey = m, small;
  if (m.channels() == 3) cv::cvtColor(m, grey, cv::COLOR_BGR2GRAY);
  if (m.channels() == 4) cv::cvtColor(m, grey, cv::COLOR_BGRA2GRAY);
  cv::resize(grey, small, {size, size}, 0, 0, cv::INTER_AREA);
  GreyImage g{size, size, std::vector<float>(std::size_t(size) * std::size_t(size))};
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) g.pixels[std::size_t(r) * std::size_t(size) + std::size_t(c)] = small.at<std::uint8_t>(r, c) / 255.0f;
  return g;
}

/// Every frame of a video file; tool::UsageError naming `option` when it cannot be read.
inline std::vector<GreyImage> video_frames(const std::string& path, int size, const std::string& option = "--video") {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw tool::UsageError(option + ": no such file '" + path + "'");
  // FFmpeg alone, quiet: OpenCV would otherwise try GStreamer after it and both print their own errors on
  // stderr before ours, which says what failed. A user's own OPENCV_FFMPEG_LOGLEVEL is kept.
  ::setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
  cv::VideoCapture capture(path, cv::CAP_FFMPEG);
  if (!capture.isOpened()) throw tool::UsageError(option + ": '" + path + "' is not a video FFmpeg can read");
  std::vector<GreyImage> frames;
  for (cv::Mat frame; capture.read(frame);) frames.push_back(to_model_frame(frame, size));
  if (frames.empty()) throw tool::UsageError(option + ": '" + path + "' has no frames");
  return frames;
}

struct BagFootage {
  std::vector<GreyImage> frames;
  std::vector<double> times_s;  ///< each frame's log time
  std::string topic, type;
};

/// A bag's camera frames (ros2::read_camera_frames, the topic named or its only camera topic); a bag cut short
/// or messages that are not images are said on stderr; tool::UsageError naming the option for a bag that
/// cannot be read.
inline BagFootage bag_frames(const std::string& path, const std::string& topic, int size) {
  ros2::BagFrames read;
  try {
    read = ros2::read_camera_frames(path, topic, size, size, 1);
  } catch (const InvalidArgument& e) {
    throw tool::UsageError("--" + e.field() + ": " + e.reason());
  }
  if (!read.truncation.empty()) std::fprintf(stderr, "%s: cut short: %s\n", path.c_str(), read.truncation.c_str());
  if (read.skipped > 0)
    std::fprintf(stderr, "%s: %zu messages on %s are not images that can be read, skipped\n", path.c_str(), read.skipped, read.topic.c_str());
  BagFootage out{{}, {}, read.topic, read.type};
  for (const robot::Image& image : read.frames) {
    out.frames.push_back(to_grey(image));
    out.times_s.push_back(image.stamp_s);
  }
  if (out.frames.empty()) throw tool::UsageError("--mcap: " + path + " has no frames on " + read.topic);
  return out;
}

/// "A:B" (either end may be left out: "A:" to the end, ":B" from the first) as [A, B) of `count` frames;
/// tool::UsageError naming `option` unless 0 <= A < B <= count.
inline std::pair<std::size_t, std::size_t> frame_range(const std::string& text, std::size_t count, const std::string& option) {
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos) throw tool::UsageError(option + ": '" + text + "' is not A:B (frame numbers, from 0, B excluded)");
  auto number = [&](std::string_view part, std::size_t fallback) {
    if (part.empty()) return fallback;
    std::size_t v = 0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (ec != std::errc() || end != part.data() + part.size()) throw tool::UsageError(option + ": '" + std::string(part) + "' is not a frame number");
    return v;
  };
  const std::string_view all(text);
  const std::size_t a = number(all.substr(0, colon), 0), b = number(all.substr(colon + 1), count);
  if (!(a < b && b <= count))
    throw tool::UsageError(option + ": " + text + " is not a range of the " + std::to_string(count) +
                           " frames (0 <= A < B <= " + std::to_string(count) + ")");
  return {a, b};
}

}  // namespace vemx::memory::tools
