// vemx-memory: SSIM of two images, and the episodic memory's speed.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "camera_options.hpp"
#include "checkpoint.hpp"
#include "footage.hpp"
#include "vemx/common/atomic_file.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/common/tool.hpp"
#include "vemx/memory/clip_buffer.hpp"
#include "vemx/memory/episodic_memory.hpp"
#include "vemx/memory/models.hpp"
#include "vemx/memory/novelty_model.hpp"
#include "vemx/memory/novelty_score.hpp"
#include "vemx/sim_backend/drive.hpp"
#include "vemx/sim_backend/sim_robot.hpp"

using namespace vemx;

namespace {

using tool::UsageError;

/// "convlstm or vae": the registry's architectures, for --help.
std::string architecture_list() {
  const std::vector<std::string> names = memory::novelty_models().architectures();
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return out;
}

memory::GreyImage read_grey(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw UsageError("cannot read image '" + path + "'");
  if (image.channels() != 1 || image.depth() != CV_8U) throw UsageError("image '" + path + "': SSIM takes 8-bit grey images");
  memory::GreyImage grey{image.cols, image.rows, std::vector<float>(std::size_t(image.cols) * std::size_t(image.rows))};
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c)
      grey.pixels[std::size_t(r) * std::size_t(image.cols) + std::size_t(c)] = image.at<std::uint8_t>(r, c) / 255.0f;
  return grey;
}

int cmd_ssim(const std::string& a, const std::string& b, const std::string& mode) {
  memory::SsimConfig config;
  try {
    config.mode = memory::ssim_mode_from_string(mode);
    std::printf("%.10f\n", memory::ssim(read_grey(a), read_grey(b), config));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return 0;
}

/// Frames of a video file or a folder of images (sorted by name), as the memory sees them (footage.hpp).
std::vector<memory::GreyImage> read_frames(const std::string& video, const std::string& folder, int size) {
  if (!video.empty()) return memory::tools::video_frames(video, size);
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") files.push_back(entry.path());
  }
  if (ec) throw UsageError("--frames: cannot read the folder '" + folder + "'");
  std::sort(files.begin(), files.end());
  std::vector<memory::GreyImage> frames;
  for (const auto& f : files) {
    const cv::Mat m = cv::imread(f.string(), cv::IMREAD_UNCHANGED);
    if (m.empty()) throw UsageError("--frames: cannot read '" + f.string() + "'");
    frames.push_back(memory::tools::to_model_frame(m, size));
  }
  return frames;
}

/// SSIM over the windows as a line chart, 0 to 1 on the vertical axis; window k at xs[k] on the horizontal
/// one (the window's index, or its log time), ticked and labelled at round values of x.
cv::Mat plot_ssim(const std::vector<double>& values, const std::vector<double>& xs, const std::string& title, const std::string& x_label) {
  const int w = 900, h = 380, left = 60, right = 30, top = 40, bottom = 60;
  const int plot_w = w - left - right, plot_h = h - top - bottom;
  const cv::Scalar black(0, 0, 0);
  cv::Mat image(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  for (double v : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const int y = int(top + (1.0 - v) * plot_h);
    cv::line(image, {left, y}, {w - right, y}, {220, 220, 220}, 1);
    cv::line(image, {left - 5, y}, {left, y}, black, 1);
    cv::putText(image, cv::format("%.2f", v), {8, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  cv::rectangle(image, {left, top}, {w - right, h - bottom}, black, 1);
  const double x_lo = xs.empty() ? 0.0 : xs.front(), x_hi = xs.empty() ? 0.0 : xs.back();
  const double span = x_hi > x_lo ? x_hi - x_lo : 1.0;
  auto px = [&](double x) { return int(std::lround(left + (x - x_lo) / span * plot_w)); };
  // Ticks at multiples of 1, 2 or 5 times a power of ten (whole windows for an index), at least 80 pixels apart.
  const double min_step = span * 80.0 / plot_w, decade = std::pow(10.0, std::floor(std::log10(min_step)));
  double step = 10 * decade;
  for (double m : {5.0, 2.0, 1.0})
    if (m * decade >= min_step) step = m * decade;
  if (std::all_of(xs.begin(), xs.end(), [](double x) { return x == std::floor(x); })) step = std::max(step, 1.0);  // an index
  const int decimals = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  for (double k = std::ceil(x_lo / step - 1e-9); !xs.empty() && k * step <= x_hi + step * 1e-9; k += 1) {
    const double x = k * step;
    const std::string label = cv::format("%.*f", decimals, std::abs(x) < step * 1e-6 ? 0.0 : x);
    int base = 0;
    const cv::Size size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
    cv::line(image, {px(x), h - bottom}, {px(x), h - bottom + 5}, black, 1);
    cv::putText(image, label, {std::clamp(px(x) - size.width / 2, 2, w - 2 - size.width), h - bottom + 10 + size.height}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, black, 1, cv::LINE_AA);
  }
  for (std::size_t i = 1; i < values.size() && i < xs.size(); ++i) {
    auto at = [&](std::size_t k) { return cv::Point(px(xs[k]), int(top + (1.0 - std::clamp(values[k], 0.0, 1.0)) * plot_h)); };
    cv::line(image, at(i - 1), at(i), {200, 80, 20}, 2, cv::LINE_AA);
  }
  cv::putText(image, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  int base = 0;
  const cv::Size name = cv::getTextSize(x_label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
  cv::putText(image, x_label, {left + plot_w / 2 - name.width / 2, h - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  return image;
}

/// What eval scores: the frames, and for a bag each frame's log time.
struct EvalFrames {
  std::vector<memory::GreyImage> frames;
  std::vector<double> times_s;  ///< a bag's: each frame's log time; empty for a video or a folder
};

int cmd_eval(const std::string& checkpoint, const std::string& video, const std::string& folder, const std::string& bag, const std::string& topic,
             const std::string& range, const std::string& csv, const std::string& plot) {
  if (int(!video.empty()) + int(!folder.empty()) + int(!bag.empty()) != 1) throw UsageError("eval: give exactly one of --video, --frames and --mcap");
  if (!topic.empty() && bag.empty()) throw UsageError("--topic: only with --mcap");
  // The windows are the ConvLSTM's clips (a recorded video, scored as the paper's model sees it).
  const std::unique_ptr<memory::NoveltyModel> model = [&] {
    try {
      return memory::tools::load_checkpoint(checkpoint, std::string(memory::ConvLstmAutoencoder::kArchitecture)).model;
    } catch (const memory::tools::CheckpointError& e) {
      throw UsageError(e.what());
    }
  }();
  const int frames_per_clip = model->frames_per_clip();
  EvalFrames input;
  if (bag.empty()) {
    input.frames = read_frames(video, folder, model->frame_width());
  } else {
    memory::tools::BagFootage footage = memory::tools::bag_frames(bag, topic, model->frame_width());
    std::printf("%s: %zu frames of %s (%s)\n", bag.c_str(), footage.frames.size(), footage.topic.c_str(), footage.type.c_str());
    input = {std::move(footage.frames), std::move(footage.times_s)};
  }
  std::size_t offset = 0;  // the range's first frame: the CSV numbers frames as the input does
  if (!range.empty()) {
    const auto [a, b] = memory::tools::frame_range(range, input.frames.size(), "--range");
    offset = a;
    input.frames = std::vector<memory::GreyImage>(input.frames.begin() + std::ptrdiff_t(a), input.frames.begin() + std::ptrdiff_t(b));
    if (!input.times_s.empty())
      input.times_s = std::vector<double>(input.times_s.begin() + std::ptrdiff_t(a), input.times_s.begin() + std::ptrdiff_t(b));
  }
  const std::vector<memory::GreyImage>& frames = input.frames;
  if (int(frames.size()) < frames_per_clip)
    throw UsageError("eval: " + std::to_string(frames.size()) + " frames, a clip needs " + std::to_string(frames_per_clip));
  std::ofstream out(csv);
  if (!out) throw UsageError("--csv: cannot write '" + csv + "'");
  out << "window,first_frame,last_frame,ssim" << (input.times_s.empty() ? "" : ",t_s") << "\n";
  out.precision(9);
  std::vector<double> values;
  for (std::size_t first = 0; first + std::size_t(frames_per_clip) <= frames.size(); ++first) {
    const memory::Clip clip(frames.begin() + std::ptrdiff_t(first), frames.begin() + std::ptrdiff_t(first) + frames_per_clip);
    const double ssim = model->score(clip).ssim;
    values.push_back(ssim);
    const std::size_t last = first + std::size_t(frames_per_clip) - 1;
    out << values.size() - 1 << "," << offset + first << "," << offset + last << "," << ssim;
    if (!input.times_s.empty()) out << "," << input.times_s[last];
    out << "\n";
  }
  const std::string window = std::to_string(frames_per_clip) + "-frame window";
  std::vector<double> xs;  // the CSV's window column, or a bag's t_s column
  for (std::size_t k = 0; k < values.size(); ++k)
    xs.push_back(input.times_s.empty() ? double(k) : input.times_s[k + std::size_t(frames_per_clip) - 1]);
  const std::string x_label = input.times_s.empty() ? "window (the CSV's window column)" : "t_s (s): log time of the window's last frame";
  if (!plot.empty() &&
      !cv::imwrite(plot, plot_ssim(values, xs, "SSIM of each " + window + ": " + std::filesystem::path(checkpoint).filename().string(), x_label)))
    throw UsageError("--plot: cannot write '" + plot + "'");
  double mean = 0, spread = 0;
  for (double v : values) mean += v / double(values.size());
  for (double v : values) spread += (v - mean) * (v - mean);
  const double stddev = values.size() > 1 ? std::sqrt(spread / double(values.size() - 1)) : 0.0;
  std::printf("%zu windows of %zu frames, mean SSIM %.4f, std %.4f; wrote %s\n", values.size(), frames.size(), mean, stddev, csv.c_str());
  return 0;
}

/// Mean and sample standard deviation of a list of scores.
struct Stats {
  std::vector<double> values;
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? 0.0 : s / double(values.size());
  }
  double stddev() const {
    double m = mean(), s = 0;
    for (double v : values) s += (v - m) * (v - m);
    return values.size() < 2 ? 0.0 : std::sqrt(s / double(values.size() - 1));
  }
  nlohmann::json json() const { return {{"mean", mean()}, {"std", stddev()}, {"clips", values.size()}}; }
};

/// What `vemx-memory rooms` scores: where the robot stands, how many windows a room, and by which score.
struct RoomsView {
  std::string from = "inside";
  int clips_per_room = 20;
  double sweep_rad = 0.5;  ///< the heading's swing either side of the line into the room
  memory::NoveltyScoreConfig score;
  memory::tools::CameraOptions camera;
  /// Beside each window, its frozen twin: the same camera poses rendered with every actor where it is at
  /// the window's newest frame, so the twin differs from the window by the actors' motion alone.
  bool frozen_control = false;
};

/// Per room (in the world's order) the windows' scores and, where asked, their frozen twins'.
struct RoomScores {
  std::vector<Stats> rooms, frozen;
};

/// Windows seen into each room of `world` (in the world's order): the robot stands on the room's doorway
/// axis, just past the doorway ("inside") or 1.5 m before it in the hall ("doorway", where the planner
/// chooses between doorways), and sweeps its heading symmetrically about the line into the room, by default
/// +-0.5 rad (a sine of 10.5 s: at most 0.3 rad/s), held by a proportional turn on its true heading, a tick
/// per camera frame. After the first frames fill the window, one window each 0.5 s is scored.
RoomScores score_rooms(memory::NoveltyModel& model, const sim::World& world, const RoomsView& view) {
  constexpr double kInside_m = 0.6, kDoorway_m = -1.5, kSweepPeriod_s = 10.5, kScoreEvery_s = 0.5;
  const double kTick_s = 1.0 / view.camera.hz;
  const int kEvery = view.camera.ticks(kScoreEvery_s);
  const double stand_m = view.from == "doorway" ? kDoorway_m : kInside_m;
  const int window = memory::window_frames(view.score, model.frames_per_clip());
  RoomScores out;
  for (const sim::Room& room : world.rooms) {
    const sim::Vec2 mid{(room.doorway_from.x + room.doorway_to.x) / 2, (room.doorway_from.y + room.doorway_to.y) / 2};
    const double along = std::atan2(room.doorway_to.y - room.doorway_from.y, room.doorway_to.x - room.doorway_from.x);
    double inward = along + M_PI / 2;
    if (!room.contains({mid.x + kInside_m * std::cos(inward), mid.y + kInside_m * std::sin(inward)})) inward += M_PI;
    sim::SimConfig config;
    config.camera = view.camera.camera(model.frame_width());
    config.camera.height = model.frame_height();
    config.start_pose = robot::Pose2{mid.x + stand_m * std::cos(inward), mid.y + stand_m * std::sin(inward), robot::normalize_angle(inward)};
    sim::SimRobot robot(world, config);
    memory::ClipBuffer buffer{std::size_t(window)};
    std::deque<robot::Pose2> poses;  // the camera's, one per frame of the window
    Stats stats, frozen;
    for (int tick = 0; int(stats.values.size()) < view.clips_per_room; ++tick) {
      const robot::Observation obs = robot.observe();
      buffer.push(memory::to_grey(obs.image));
      poses.push_back(robot.true_pose());
      if (poses.size() > std::size_t(window)) poses.pop_front();
      if (buffer.full() && tick % kEvery == 0) {
        stats.values.push_back(memory::score_window(model, buffer.clip(), view.score, {}).ssim);
        if (view.frozen_control) {
          memory::Clip twin;
          for (const robot::Pose2& pose : poses) twin.push_back(memory::to_grey(robot.render_from(pose)));
          frozen.values.push_back(memory::score_window(model, twin, view.score, {}).ssim);
        }
      }
      const double target = inward + view.sweep_rad * std::sin(2 * M_PI * (tick + 1) * kTick_s / kSweepPeriod_s);
      const double turn = std::clamp(robot::normalize_angle(target - obs.odom_pose.yaw_rad) / kTick_s, -0.6, 0.6);
      robot.command({0.0, turn});
      robot.advance(kTick_s);
    }
    out.rooms.push_back(std::move(stats));
    if (view.frozen_control) out.frozen.push_back(std::move(frozen));
  }
  return out;
}

/// Per room kind (sorted by name), the scores of `rooms` pooled.
std::map<std::string, Stats> by_kind(const sim::World& world, const std::vector<Stats>& rooms) {
  std::map<std::string, Stats> kinds;
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    Stats& k = kinds[std::string(sim::to_string(world.rooms[i].kind))];
    k.values.insert(k.values.end(), rooms[i].values.begin(), rooms[i].values.end());
  }
  return kinds;
}

/// The score's options of `vemx-memory rooms` (and threshold), named as the trial settings memory.score.*.
/// The score's options (--score, --window, --lag, --scored-frame, --feed-order, --align) as a score.
memory::NoveltyScoreConfig score_of(const std::string& kind, int window, int lag, int scored_frame, const std::string& order, int align_px) {
  memory::NoveltyScoreConfig c;
  c.kind = *fields::value_of(memory::kScoreKinds, kind);  // the options' IsMember checks have let only these through
  c.feed_order = *fields::value_of(memory::kFeedOrders, order);
  c.window_frames = window;
  c.lag_frames = lag;
  c.scored_frame = scored_frame;
  c.align_px = align_px;
  return c;
}

/// Refuses, as a usage error named by the option that sets the field, a score that does not fit the model.
void check_score(const memory::NoveltyScoreConfig& score, const memory::NoveltyModel& model) {
  try {
    memory::validate(score, model.frames_per_clip());
  } catch (const InvalidArgument& e) {
    const std::map<std::string, std::string> options{
        {"window_frames", "--window"}, {"lag_frames", "--lag"}, {"scored_frame", "--scored-frame"}, {"align_px", "--align"}};
    const auto option = options.find(e.field());
    throw UsageError((option == options.end() ? e.field() : option->second) + ": " + e.reason());
  }
}

/// Windows seen into each room; per room and per anomaly kind the mean and standard deviation of their
/// score; with a control world (the same rooms, e.g. its actors held still) both side by side and, per
/// kind, the motion effect: the world's mean less the control's.
int cmd_rooms(const std::string& checkpoint, const std::string& world_name, const std::string& control_name, const RoomsView& view, bool json_only) {
  // Any architecture: the model scores its own clip, the newest frames_per_clip() frames of the window (the
  // ConvLSTM the clip of 10, the VAE, as in the paper's code, the newest frame alone).
  std::unique_ptr<memory::NoveltyModel> model;
  try {
    model = memory::tools::load_checkpoint(checkpoint).model;
  } catch (const memory::tools::CheckpointError& e) {
    throw UsageError(e.what());
  }
  check_score(view.score, *model);
  const sim::World world = sim::load_world(world_name);
  std::optional<sim::World> control;
  if (!control_name.empty()) {
    control = sim::load_world(control_name);
    bool same = control->rooms.size() == world.rooms.size();
    for (std::size_t i = 0; same && i < world.rooms.size(); ++i)
      same = control->rooms[i].id == world.rooms[i].id && control->rooms[i].kind == world.rooms[i].kind;
    if (!same) throw UsageError("--control: " + control->name + " does not have " + world.name + "'s rooms (ids and kinds, in order)");
  }
  if (control && view.frozen_control) throw UsageError("--frozen-control: one control at a time, not beside --control");
  const RoomScores scored = score_rooms(*model, world, view);
  const std::vector<Stats>& rooms = scored.rooms;
  const std::vector<Stats> control_rooms = control ? score_rooms(*model, *control, view).rooms : scored.frozen;
  const bool has_control = control || view.frozen_control;
  const std::string control_label = control ? control->name : "frozen twins";
  const std::map<std::string, Stats> kinds = by_kind(world, rooms);
  const std::map<std::string, Stats> control_kinds = has_control ? by_kind(world, control_rooms) : std::map<std::string, Stats>{};

  nlohmann::json kinds_json = nlohmann::json::object(), rooms_json = nlohmann::json::array();
  for (const auto& [kind, stats] : kinds) {
    kinds_json[kind] = stats.json();
    if (has_control) {
      kinds_json[kind]["control"] = control_kinds.at(kind).json();
      kinds_json[kind]["motion_effect"] = stats.mean() - control_kinds.at(kind).mean();
    }
  }
  for (std::size_t i = 0; i < rooms.size(); ++i) {
    nlohmann::json r = rooms[i].json();
    r["id"] = world.rooms[i].id;
    r["kind"] = sim::to_string(world.rooms[i].kind);
    if (has_control) r["control"] = control_rooms[i].json();
    rooms_json.push_back(std::move(r));
  }
  if (!json_only) {
    std::printf("Score per anomaly kind (%s, %s, score %s, %s, %d windows per room, ", world.name.c_str(), checkpoint.c_str(),
                memory::describe(view.score).c_str(), view.camera.describe().c_str(), view.clips_per_room);
    if (view.from == "doorway")
      std::printf("seen from 1.5 m before the doorway, sweeping +-%.2f rad about the line into the room)\n", view.sweep_rad);
    else
      std::printf("seen from inside, sweeping +-%.2f rad about the line into the room)\n", view.sweep_rad);
    if (has_control) std::printf("  %-16s %-22s %-22s %s\n", "kind", world.name.c_str(), control_label.c_str(), "motion effect");
    for (const auto& [kind, stats] : kinds) {
      if (has_control) {
        const Stats& c = control_kinds.at(kind);
        std::printf("  %-16s %.4f +- %.4f (%3zu)   %.4f +- %.4f (%3zu)   %+.4f\n", kind.c_str(), stats.mean(), stats.stddev(), stats.values.size(),
                    c.mean(), c.stddev(), c.values.size(), stats.mean() - c.mean());
      } else {
        std::printf("  %-16s %.4f +- %.4f (%zu windows)\n", kind.c_str(), stats.mean(), stats.stddev(), stats.values.size());
      }
    }
  }
  nlohmann::json out{{"world", world.name},
                     {"from", view.from},
                     {"sweep_rad", view.sweep_rad},
                     {"score", memory::to_json(view.score)},
                     {"camera", view.camera.to_json()},
                     {"kinds", kinds_json},
                     {"rooms", rooms_json}};
  if (has_control) out["control"] = control ? control->name : "frozen";
  std::cout << out.dump() << std::endl;
  return 0;
}

/// A checkpoint's curiosity threshold by memory's rule (novelty_threshold.hpp) from its SSIM on held-out clips
/// of a drive (by default the baseline world's held-out drive, the clips trials measure forgetting on);
/// `write`: into the manifest beside the checkpoint (the weights and so the id unchanged).
int cmd_threshold(const std::string& checkpoint, const std::string& world_name, std::uint64_t seed, int clips,
                  const memory::NoveltyScoreConfig& score, const memory::tools::CameraOptions& camera, bool write, bool json_only) {
  memory::tools::LoadedCheckpoint loaded;
  try {
    loaded = memory::tools::load_checkpoint(checkpoint);
  } catch (const memory::tools::CheckpointError& e) {
    throw UsageError(e.what());
  }
  memory::NoveltyModel& model = *loaded.model;
  check_score(score, model);
  const sim::World world = sim::load_world(world_name);
  // A clip each 2.5 s, as vemx-train's held-out drive and the trials' baseline clips (25 ticks at 10 Hz).
  const int window = std::max(memory::window_frames(score, model.frames_per_clip()), 10);  // the drive's clips: 10 frames or the window
  std::vector<double> scores;
  for (const sim::ImageClip& images :
       sim::drive_clips(world, seed, clips, camera.ticks(2.5), camera.camera(model.frame_width()), camera.hz, window)) {
    const memory::Clip frames = memory::to_grey(images);
    const memory::Clip clip(frames.end() - memory::window_frames(score, model.frames_per_clip()), frames.end());
    scores.push_back(memory::score_window(model, clip, score, {}).ssim);
  }
  const memory::HeldOutSsim held_out = memory::summarize_held_out(scores);
  model_store::NoveltyThreshold record = memory::tools::threshold_record(held_out, world.name, seed);
  if (!camera.is_default()) record.clips += ", " + camera.describe();
  record.score = memory::to_json(score);
  if (write) {
    model_store::Manifest manifest = loaded.manifest;
    manifest.novelty_threshold = record;
    write_file_atomically(checkpoint + ".json", model_store::to_json(manifest).dump(2) + "\n");
  }
  const nlohmann::json out = {{"checkpoint", checkpoint},
                              {"architecture", loaded.manifest.architecture},
                              {"clips", record.clips},
                              {"held_out_clips", held_out.clips},
                              {"held_out_mean", held_out.mean},
                              {"held_out_std", held_out.stddev},
                              {"rule", record.rule},
                              {"score", record.score},
                              {"threshold", record.ssim},
                              {"written", write}};
  if (json_only) {
    std::cout << out.dump() << std::endl;
  } else {
    std::printf("%s (%s): held-out score %.4f +- %.4f over %d clips of %s, score %s -> threshold %.4f (%s)%s\n", checkpoint.c_str(),
                loaded.manifest.architecture.c_str(), held_out.mean, held_out.stddev, held_out.clips, record.clips.c_str(),
                memory::describe(score).c_str(), record.ssim, record.rule.c_str(), write ? "; written to its manifest" : "");
  }
  return 0;
}

/// "[32, 4, 3, 3]".
std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

/// Every architecture of the registry: in proto/PROTOCOL.md's form (§5.6, which the tests hold to the
/// registry), or as JSON.
int cmd_architectures(bool json_only) {
  const memory::NoveltyModelRegistry& registry = memory::novelty_models();
  nlohmann::json all = nlohmann::json::array();
  std::string markdown;
  for (const std::string& name : registry.architectures()) {
    const memory::Architecture& a = registry.at(name);
    nlohmann::json hyperparameters = nlohmann::json::array(), tensors = nlohmann::json::array();
    markdown += "#### `" + name + "`\n\n- summary: " + a.summary + "\n- learns during a trial: " + (a.learns_online ? "yes" : "no") +
                "\n- rules: " + (a.rules.empty() ? "none" : a.rules) +
                "\n\n| hyperparameter | type | default | unit | range | meaning |\n|---|---|---|---|---|---|\n";
    for (const memory::Hyperparameter& h : a.hyperparameters) {
      markdown += "| `" + h.key + "` | " + h.type + " | " + h.default_value + " | " + h.unit + " | " + h.range + " | " + h.doc + " |\n";
      hyperparameters.push_back(
          {{"key", h.key}, {"type", h.type}, {"default", h.default_value}, {"unit", h.unit}, {"range", h.range}, {"doc", h.doc}});
    }
    markdown += "\n| tensor | shape |\n|---|---|\n";
    for (const memory::TensorShape& t : registry.default_tensors(name)) {
      markdown += "| `" + t.name + "` | " + shape_text(t.shape) + " |\n";
      tensors.push_back({{"name", t.name}, {"shape", t.shape}});
    }
    markdown += "\n";
    all.push_back({{"architecture", name},
                   {"summary", a.summary},
                   {"learns_online", a.learns_online},
                   {"rules", a.rules},
                   {"hyperparameters", hyperparameters},
                   {"tensors", tensors}});
  }
  if (json_only)
    std::cout << all.dump() << std::endl;
  else
    std::cout << markdown;
  return 0;
}

template <typename F>
double rate_hz(int count, F&& body) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < count; ++i) body();
  return count / std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// One core's fused multiply-add peak on the development machine (AVX-512, 2 FMA units; DESIGN.md), for the
/// floor the bench prints beside its figures.
constexpr double kFmaPeakGflopPerS = 230.0;

int cmd_bench(bool json_only, bool layer_norm) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> pixel(0.0f, 1.0f);
  auto frame = [&] {
    memory::GreyImage f{64, 64, std::vector<float>(64 * 64)};
    for (float& p : f.pixels) p = pixel(rng);
    return f;
  };
  // Distinct clips for the figures of a clip from scratch, and a stream of clips two frames apart, as a
  // trial scores them (a clip every memory.score_every_ticks = 2 ticks), whose frames the model has mostly
  // encoded already.
  const int frames = 10, stride = 2;
  std::vector<memory::Clip> fresh_clips(100);
  for (memory::Clip& c : fresh_clips)
    for (int i = 0; i < frames; ++i) c.push_back(frame());
  std::vector<memory::GreyImage> stream;
  for (int i = 0; i < frames + stride * 199; ++i) stream.push_back(frame());
  std::vector<memory::Clip> sliding_clips;
  for (std::size_t first = 0; first + frames <= stream.size(); first += stride)
    sliding_clips.emplace_back(stream.begin() + std::ptrdiff_t(first), stream.begin() + std::ptrdiff_t(first + frames));
  const memory::Clip& clip = fresh_clips.front();
  auto each = [](const std::vector<memory::Clip>& clips, auto&& body) {
    return [&clips, body, next = std::size_t(0)]() mutable { body(clips[next++ % clips.size()]); };
  };

  memory::ConvLstmConfig convlstm_config;
  convlstm_config.layer_norm = layer_norm;
  memory::ConvLstmAutoencoder convlstm(convlstm_config);
  for (int i = 0; i < 5; ++i) convlstm.reconstruct(clip), convlstm.train_step(clip);  // warm-up
  // The reference path (plain torch ops, the recurrence step by step: the way it was run before), timed
  // beside the default in this run.
  convlstm.set_reference_path(true);
  const double reference_infer_hz = rate_hz(100, [&] { convlstm.reconstruct(clip); });
  const double reference_train_hz = rate_hz(30, [&] { convlstm.train_step(clip); });
  const double reference_ssim = memory::score_reconstruction(clip, convlstm.reconstruct(clip), {}).ssim;
  convlstm.set_reference_path(false);
  // The same weights both ways: the SSIM must not move (the test bounds it at 1e-4).
  const double ssim_difference = std::abs(memory::score_reconstruction(clip, convlstm.reconstruct(clip), {}).ssim - reference_ssim);
  const double infer_hz = rate_hz(100, each(fresh_clips, [&](const memory::Clip& c) { convlstm.reconstruct(c); }));
  const double sliding_infer_hz = rate_hz(200, each(sliding_clips, [&](const memory::Clip& c) { convlstm.reconstruct(c); }));
  // What the frames encoded for the last clip change: each sliding clip's SSIM against the same clip's from scratch.
  double sliding_ssim_difference = 0.0;
  for (std::size_t i = 0; i < 20; ++i) {
    const double sliding = memory::score_reconstruction(sliding_clips[i], convlstm.reconstruct(sliding_clips[i]), {}).ssim;
    memory::ConvLstmAutoencoder scratch(convlstm_config);
    scratch.copy_weights_from(convlstm);
    const double from_scratch = memory::score_reconstruction(sliding_clips[i], scratch.reconstruct(sliding_clips[i]), {}).ssim;
    sliding_ssim_difference = std::max(sliding_ssim_difference, std::abs(sliding - from_scratch));
  }
  const double train_hz = rate_hz(30, [&] { convlstm.train_step(clip); });
  convlstm.set_profiling(true);
  const int profiled = 30;
  for (int i = 0; i < profiled; ++i) convlstm.reconstruct(fresh_clips[std::size_t(i)]);
  nlohmann::json layers = nlohmann::json::array();
  for (const memory::LayerTime& t : convlstm.layer_times()) {
    const double ms = 1e3 * t.seconds / profiled;
    layers.push_back({{"layer", t.layer}, {"ms", ms}, {"gflop", t.gflop}, {"gflop_per_s", t.gflop / (ms / 1e3)}});
  }

  memory::VaeBaseline vae;
  const memory::GreyImage one = clip.front();
  for (int i = 0; i < 5; ++i) vae.reconstruct(one), vae.train_step(one);
  const double vae_infer_hz = rate_hz(200, [&] { vae.reconstruct(one); });
  const double vae_train_hz = rate_hz(100, [&] { vae.train_step(one); });

  // The real robot's arrangement: the inference twin scores every clip while the learner trains on its
  // own thread (the second core) and publishes weights every 90 frames.
  memory::EpisodicMemoryConfig twins_config;
  twins_config.learning = true;
  twins_config.learner_thread = memory::LearnerThread::own;
  memory::EpisodicMemory twins(std::make_unique<memory::ConvLstmAutoencoder>(convlstm_config), twins_config);
  const auto twins_start = std::chrono::steady_clock::now();
  const double twins_infer_hz = rate_hz(400, each(sliding_clips, [&](const memory::Clip& c) {
                                          twins.score(c);
                                          twins.learn_async(c);
                                        }));
  const memory::LearnerStats learnt = twins.learner_stats();
  const double twins_learn_hz = double(learnt.steps) / std::chrono::duration<double>(std::chrono::steady_clock::now() - twins_start).count();

  const double gflop = convlstm.forward_gflop();
  nlohmann::json result = {{"input", "64x64 grey, batch 1, one thread"},
                           {"convlstm_layer_norm", layer_norm},
                           {"convlstm_infer_hz", infer_hz},
                           {"convlstm_train_hz", train_hz},
                           {"convlstm_reference_infer_hz", reference_infer_hz},  // plain torch ops, as before: the same run's baseline
                           {"convlstm_reference_train_hz", reference_train_hz},
                           {"convlstm_reference_ssim_difference", ssim_difference},
                           {"convlstm_sliding_infer_hz", sliding_infer_hz},  // clips 2 frames apart: 8 of 10 frames encoded already
                           {"convlstm_sliding_ssim_difference", sliding_ssim_difference},
                           // The floor: the clip's FLOPs at one core's FMA peak (~230 GFLOP/s on the development machine, DESIGN.md).
                           {"convlstm_infer_hz_at_fma_peak", kFmaPeakGflopPerS / gflop},
                           {"convlstm_train_hz_at_fma_peak", kFmaPeakGflopPerS / (3.0 * gflop)},
                           {"convlstm_gflop_per_clip", gflop},
                           {"convlstm_infer_gflop_per_s", gflop * infer_hz},
                           {"convlstm_train_gflop_per_s", 3.0 * gflop * train_hz},  // forward plus a backward of about twice its cost
                           {"convlstm_parameters", convlstm.parameter_count()},
                           {"convlstm_layers", layers},
                           {"twins_infer_hz", twins_infer_hz},  // scoring clips 2 frames apart (plus SSIM) beside a learner thread
                           {"twins_learn_hz", twins_learn_hz},
                           {"twins_copies", learnt.copies},
                           {"vae_infer_hz", vae_infer_hz},
                           {"vae_train_hz", vae_train_hz},
                           {"vae_gflop_per_frame", vae.forward_gflop()},
                           {"vae_parameters", vae.parameter_count()}};
  if (!json_only) {
    std::printf(
        "vemx-memory bench (64x64, batch 1, one thread)\n  convlstm: %.1f Hz inference, %.1f Hz training, %.2f GFLOP per clip, "
        "%.1f GFLOP/s in inference (floor at one core's FMA peak: %.0f Hz, %.0f Hz)\n"
        "  convlstm on clips 2 frames apart, as a trial scores them: %.1f Hz inference; SSIM difference from scratch %.1e\n"
        "  convlstm reference path (before): %.1f Hz inference, %.1f Hz training; SSIM difference %.1e\n"
        "  twins: %.1f Hz scoring beside a learner thread at %.1f Hz\n  vae: %.1f Hz inference, %.1f Hz training\n",
        infer_hz, train_hz, gflop, gflop * infer_hz, kFmaPeakGflopPerS / gflop, kFmaPeakGflopPerS / (3.0 * gflop), sliding_infer_hz,
        sliding_ssim_difference, reference_infer_hz, reference_train_hz, ssim_difference, twins_infer_hz, twins_learn_hz, vae_infer_hz, vae_train_hz);
  }
  std::cout << result.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);  // our own messages say what failed
  CLI::App app{"vemx-memory: SSIM of two images, scoring recorded video with a checkpoint, and the memory's speed"};
  app.require_subcommand(1);
  std::string a, b, mode = "gaussian";
  bool json_only = false, no_layer_norm = false;
  auto* ssim = app.add_subcommand("ssim", "print the SSIM of two grey images of one size, a plain number");
  ssim->add_option("A", a, "first image (8-bit grey PNG)")->required();
  ssim->add_option("B", b, "second image")->required();
  ssim->add_option("--mode", mode, "gaussian (default) or skimage");
  auto* bench = app.add_subcommand("bench", "time the ConvLSTM autoencoder and the VAE at 64x64 on one thread");
  bench->add_flag("--json", json_only, "print only the JSON object");
  bench->add_flag("--no-layer-norm", no_layer_norm, "time the ConvLSTM without its LayerNorms");
  std::string checkpoint, video, folder, bag, topic, csv, plot;
  auto* eval = app.add_subcommand("eval", "score every 10-frame window of a recorded video, a folder of frames or a bag's camera topic");
  eval->add_option("--model", checkpoint, "checkpoint file (its manifest beside it, as vemx-train writes them)")->required();
  eval->add_option("--video", video, "video file (OpenCV)");
  eval->add_option("--frames", folder, "folder of .png/.jpg frames, in name order");
  eval->add_option("--mcap", bag, "MCAP bag (ros2 bag, vemx's recordings): its sensor_msgs/Image (rgb8, bgr8, mono8) or CompressedImage topic");
  eval->add_option("--topic", topic, "--mcap: the camera topic (default: the bag's only one)");
  std::string range;
  eval->add_option("--range", range, "only frames A:B of the input (from 0, B excluded; A: to the end)");
  eval->add_option("--csv", csv, "CSV to write: window, first_frame, last_frame, ssim (and with --mcap t_s, the newest frame's log time)")
      ->required();
  eval->add_option("--plot", plot, "PNG chart of the SSIM over the windows");
  std::string world = "eight_rooms", control;
  RoomsView rooms_view;
  std::string score_kind = "reconstruction", feed_order = "oldest_first";
  const memory::NoveltyScoreConfig score_defaults;
  int score_window = score_defaults.window_frames, score_lag = score_defaults.lag_frames, scored_frame = score_defaults.scored_frame,
      align_px = score_defaults.align_px;
  auto* rooms = app.add_subcommand("rooms", "score of windows seen into each room, per anomaly kind (beside a control world's)");
  rooms->add_option("--model", checkpoint, architecture_list() + " checkpoint file (its manifest beside it)")->required();
  rooms->add_option("--world", world, "shipped world or world file (default eight_rooms)");
  rooms->add_option("--control", control,
                    "a world of the same rooms to score beside it (eight_rooms_still: every actor held at its first waypoint), with the motion "
                    "effect per kind");
  rooms->add_option("--clips", rooms_view.clips_per_room, "windows per room (default 20)")->check(CLI::Range(1, 10000));
  rooms
      ->add_option("--from", rooms_view.from,
                   "inside (just past the doorway, default) or doorway (1.5 m before it, in the hall); either way the robot sweeps +-0.5 rad "
                   "about the line into the room")
      ->check(CLI::IsMember({"inside", "doorway"}));
  rooms
      ->add_option("--sweep", rooms_view.sweep_rad, "the heading's swing either side of the line into the room, rad (default 0.5; 0: held facing it)")
      ->check(CLI::Range(0.0, 1.5));
  auto score_options = [&](CLI::App* command) {
    command->add_option("--score", score_kind, "reconstruction (each frame against its own, the paper's text; default) or lagged (the paper's code)")
        ->check(CLI::IsMember({"reconstruction", "lagged"}));
    command->add_option("--window", score_window, "lagged: frames kept (default 15)");
    command->add_option("--lag", score_lag, "lagged: frames from the ground-truth frame to the reconstructed one (default 10)");
    command->add_option("--scored-frame", scored_frame, "lagged: frames back from the newest whose reconstruction is scored (default 4)");
    command->add_option("--feed-order", feed_order, "oldest_first (default, how vemx's checkpoints are trained) or newest_first (the paper's code)")
        ->check(CLI::IsMember({"oldest_first", "newest_first"}));
    command->add_option("--align", align_px,
                        "lagged: align the pair by the best sideways shift up to this many pixels first (default 0: not aligned)");
  };
  score_options(rooms);
  rooms_view.camera.add_to(*rooms);
  rooms->add_flag("--frozen-control", rooms_view.frozen_control,
                  "beside each window its frozen twin (the same camera poses, every actor held where it is at the window's newest frame), "
                  "with the motion effect per kind: motion alone, not where the actors are");
  rooms->add_flag("--json", json_only, "print only the JSON object");
  std::string threshold_world = "eight_rooms_empty";
  std::uint64_t threshold_seed = 1000;
  int threshold_clips = 40;
  bool write = false;
  auto* threshold = app.add_subcommand("threshold", "a checkpoint's curiosity threshold from its SSIM on held-out clips (mean - 2.5 std)");
  threshold->add_option("--model", checkpoint, architecture_list() + " checkpoint file (its manifest beside it)")->required();
  threshold->add_option("--world", threshold_world, "world of the held-out drive (default eight_rooms_empty, the baseline world)");
  threshold->add_option("--seed", threshold_seed, "seed of the held-out drive (default 1000, vemx-train's and the trials' held-out drive)");
  threshold->add_option("--clips", threshold_clips, "held-out clips (default 40)")->check(CLI::Range(2, 10000));
  threshold->add_flag("--write", write, "write the threshold (and the score it was derived under) into the checkpoint's manifest");
  score_options(threshold);
  memory::tools::CameraOptions threshold_camera;
  threshold_camera.add_to(*threshold);
  threshold->add_flag("--json", json_only, "print only the JSON object");
  auto* architectures = app.add_subcommand("architectures", "every model architecture: hyperparameters and tensors, as proto/PROTOCOL.md lists them");
  architectures->add_flag("--json", json_only, "print one JSON array instead");
  return tool::run(
      "vemx-memory", app, argc, argv,
      [&] {
    if (ssim->parsed()) return cmd_ssim(a, b, mode);
    if (bench->parsed()) return cmd_bench(json_only, !no_layer_norm);
    if (eval->parsed()) return cmd_eval(checkpoint, video, folder, bag, topic, range, csv, plot);
    if (rooms->parsed()) {
      rooms_view.score = score_of(score_kind, score_window, score_lag, scored_frame, feed_order, align_px);
      return cmd_rooms(checkpoint, world, control, rooms_view, json_only);
    }
    if (architectures->parsed()) return cmd_architectures(json_only);
    if (threshold->parsed())
      return cmd_threshold(checkpoint, threshold_world, threshold_seed, threshold_clips,
                           score_of(score_kind, score_window, score_lag, scored_frame, feed_order, align_px), threshold_camera, write, json_only);
    return tool::kExitFailure;
      },
      {tool::exit_rule<sim::WorldError>(tool::kExitUsage)});
}
