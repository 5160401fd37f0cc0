// A trial's MCAP recording: every topic at its rate in robot time, the values the trial had, a recording cut
// short, the bag reader's refusals, vemx-memory eval on a recording reproducing the trial's SSIM, and an
// independent reader (Node: @mcap/core + @foxglove/rosmsg2-serialization, as Foxglove reads a bag) decoding
// every message against its schema.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "../support/shipped_checkpoint.hpp"
#include "vemx/common/errors.hpp"
#include "vemx/explorer/trial.hpp"
#include "vemx/mcap/mcap.hpp"
#include "vemx/model_store/store.hpp"
#include "vemx/recording/trial_recording.hpp"
#include "vemx/ros2_backend/bag.hpp"
#include "vemx/ros2_backend/recorder.hpp"
#include "vemx/sim_host/sim_host.hpp"

namespace vemx {
namespace {

namespace fs = std::filesystem;

fs::path temp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vemx-recording-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

explorer::ModelCheckpoint shipped_convlstm() { return test::shipped_checkpoint("baseline-convlstm.pt"); }

/// What the trial told its observers, to hold the recording to.
struct Seen : explorer::TrialObserver {
  std::vector<std::pair<int, double>> ssim;  // tick, clip SSIM
  int goals = 0, frontier_sets = 0, room_events = 0, ticks = 0;
  nlohmann::json rooms = nlohmann::json::array();  // each room event as /vemx/rooms should carry it
  std::vector<robot::Pose2> poses;
  std::function<void(int)> on_tick;
  void on_event(const explorer::TrialEvent& e) override {
    if (const auto* s = std::get_if<explorer::SsimEvent>(&e.body)) ssim.emplace_back(e.tick, s->ssim);
    goals += std::holds_alternative<explorer::GoalEvent>(e.body);
    frontier_sets += std::holds_alternative<explorer::FrontiersEvent>(e.body);
    if (const auto* r = std::get_if<explorer::RoomEvent>(&e.body)) {
      ++room_events;
      const char* what = r->what == explorer::RoomEvent::What::entered ? "entered" : r->what == explorer::RoomEvent::What::left ? "left" : "explored";
      rooms.push_back({{"event", what}, {"room", r->room_id}, {"kind", r->kind}, {"anomalous", r->anomalous}, {"t_s", e.t_s}, {"tick", e.tick}});
    }
  }
  void on_observation(int tick, double, const robot::Observation& obs) override {
    ++ticks;
    poses.push_back(obs.odom_pose);
    if (on_tick) on_tick(tick);
  }
};

struct Recorded {
  fs::path file;
  Seen seen;
  recording::RecordingSummary summary;
};

/// A trial of `seconds` of robot time on eight_rooms (lstm-inference, seed 3, unless told), recorded.
Recorded record_trial(const std::string& name, double seconds, recording::RecordingOptions options = {}, std::function<void(int)> on_tick = {},
                      explorer::Condition condition = explorer::Condition::lstm_inference, std::uint64_t seed = 3) {
  Recorded out;
  out.file = temp_path(name);
  explorer::TrialConfig config;
  config.world = "eight_rooms";
  config.seed = seed;
  config.condition = condition;
  config.duration_s = seconds;
  config.record = true;
  std::optional<explorer::ModelCheckpoint> model;
  if (condition != explorer::Condition::frontier) model = shipped_convlstm();
  sim_host::SimHost host;
  explorer::HostedRun run(host, config, model);
  explorer::Trial& trial = run.trial();
  recording::TrialRecording recording(out.file.string(), options);
  recording.attach(trial);
  out.seen.on_tick = std::move(on_tick);
  trial.add_observer(&out.seen);
  trial.add_observer(&recording);
  trial.run();
  out.summary = recording.finish();
  return out;
}

/// One 20 s trial shared by the tests that only read it.
const Recorded& twenty_seconds() {
  static const Recorded recorded = record_trial("twenty.mcap", 20.0);
  return recorded;
}

std::map<std::string, std::uint64_t> counts_by_topic(const mcap::Reader& reader) {
  std::map<std::string, std::uint64_t> counts;
  for (const auto& [id, channel] : reader.channels()) {
    const auto it = reader.statistics().channel_message_counts.find(id);
    counts[channel.topic] = it == reader.statistics().channel_message_counts.end() ? 0 : it->second;
  }
  return counts;
}

TEST(TrialRecording, HoldsEveryTopicAtItsRateInRobotTime) {
  const Recorded& r = twenty_seconds();
  ASSERT_TRUE(r.summary.error.empty()) << r.summary.error;
  EXPECT_EQ(r.summary.bytes, fs::file_size(r.file));
  const mcap::Reader reader(r.file.string());
  EXPECT_TRUE(reader.indexed());
  EXPECT_EQ(reader.profile(), "ros2");
  EXPECT_TRUE(reader.truncation().empty());
  ASSERT_EQ(reader.channels().size(), ros2::recorded_topics().size());
  for (const auto& [id, channel] : reader.channels()) {
    EXPECT_EQ(channel.message_encoding, "cdr") << channel.topic;
    const mcap::Schema& schema = reader.schemas().at(channel.schema_id);
    EXPECT_EQ(schema.encoding, "ros2msg") << channel.topic;
    bool listed = false;
    for (const auto& t : ros2::recorded_topics()) listed |= t.topic == channel.topic && t.type == schema.name;
    EXPECT_TRUE(listed) << channel.topic << " " << schema.name;
  }
  // 20 s at 10 Hz: ticks 0 to 200, each observed (the last one ends the trial).
  ASSERT_EQ(r.seen.ticks, 201);
  const std::map<std::string, std::uint64_t> expected = {
      {"/odom", 201},
      {"/tf", 201},
      {"/camera/image_raw", 201},
      {"/tf_static", 1},
      {"/scan", 101},     // 5 Hz: 0, 0.2, ... 20 s
      {"/map", 21},       // 1 Hz
      {"/vemx/path", 5},  // every 5 s
      {"/vemx/ssim", r.seen.ssim.size()},
      {"/vemx/goal", std::uint64_t(r.seen.goals)},
      {"/vemx/frontiers", std::uint64_t(r.seen.frontier_sets)},
      {"/vemx/rooms", std::uint64_t(r.seen.room_events)},
  };
  EXPECT_EQ(counts_by_topic(reader), expected);
  EXPECT_EQ(r.summary.messages, expected);
  EXPECT_EQ(r.seen.ssim.size(), 96u);  // a full clip from tick 9, scored every 2 ticks: ticks 10, 12, ... 200
  EXPECT_GT(r.seen.goals, 0);

  // Log times are robot time: the i-th odometry at i ticks; the SSIM at its tick; all in order.
  std::map<std::uint16_t, std::string> topic_of;
  for (const auto& [id, channel] : reader.channels()) topic_of[id] = channel.topic;
  std::vector<std::uint64_t> odom_times, ssim_times;
  std::uint64_t previous = 0;
  bool in_order = true;
  reader.for_each_message([&](const mcap::Message& m) {
    in_order &= m.log_time_ns >= previous;
    previous = m.log_time_ns;
    if (topic_of[m.channel_id] == "/odom") odom_times.push_back(m.log_time_ns);
    if (topic_of[m.channel_id] == "/vemx/ssim") ssim_times.push_back(m.log_time_ns);
  });
  EXPECT_TRUE(in_order);
  ASSERT_EQ(odom_times.size(), 201u);
  for (std::size_t i = 0; i < odom_times.size(); i += 50) EXPECT_NEAR(double(odom_times[i]), double(i) * 1e8, 1e3) << i;
  ASSERT_EQ(ssim_times.size(), r.seen.ssim.size());
  for (std::size_t i = 0; i < ssim_times.size(); ++i) EXPECT_NEAR(double(ssim_times[i]), double(r.seen.ssim[i].first) * 1e8, 1e3) << i;
}

/// What the independent reader (recording_peer.mjs) makes of a recording.
nlohmann::json peer_reading(const fs::path& file) {
  const std::string command =
      std::string(VEMX_NODE) + " " + VEMX_RECORDING_PEER_SCRIPT + " " + VEMX_MCAP_PEER_DIR + " " + VEMX_CDR_PEER_DIR + " " + file.string() + " 2>&1";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return nullptr;
  std::string text;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) text.append(buffer, n);
  const int rc = ::pclose(pipe);
  EXPECT_EQ(rc, 0) << text;
  return rc == 0 ? nlohmann::json::parse(text) : nlohmann::json(nullptr);
}

TEST(TrialRecording, AnIndependentReaderDecodesEveryMessageAgainstItsSchema) {
  const Recorded& r = twenty_seconds();
  const nlohmann::json peer = peer_reading(r.file);
  ASSERT_TRUE(peer.is_object());
  EXPECT_EQ(peer["profile"], "ros2");
  EXPECT_TRUE(peer["errors"].empty()) << peer["errors"].dump();
  EXPECT_TRUE(peer["in_order"].get<bool>());
  EXPECT_TRUE(peer["whole"].get<bool>()) << "a message's bytes were more than the message its schema describes";
  EXPECT_GE(peer["chunks"].get<int>(), 1);
  for (const auto& t : ros2::recorded_topics()) {
    EXPECT_EQ(peer["channels"][t.topic]["schema"], t.type);
    EXPECT_EQ(peer["channels"][t.topic]["schema_encoding"], "ros2msg");
    EXPECT_EQ(peer["channels"][t.topic]["message_encoding"], "cdr");
    EXPECT_EQ(peer["counts"].value(t.topic, std::uint64_t(0)), r.summary.messages.at(t.topic)) << t.topic;
  }
  // The values the trial had, as the peer decoded them.
  ASSERT_EQ(peer["ssim"].size(), r.seen.ssim.size());
  for (std::size_t i = 0; i < r.seen.ssim.size(); ++i) EXPECT_EQ(peer["ssim"][i].get<double>(), double(float(r.seen.ssim[i].second))) << i;
  const auto& odom = peer["odom_first"];
  EXPECT_NEAR(odom["x"].get<double>(), r.seen.poses.front().x_m, 1e-9);
  EXPECT_NEAR(odom["y"].get<double>(), r.seen.poses.front().y_m, 1e-9);
  EXPECT_NEAR(odom["yaw"].get<double>(), r.seen.poses.front().yaw_rad, 1e-9);
  EXPECT_EQ(odom["frame"], "odom");
  EXPECT_EQ(odom["child"], "base_footprint");
  EXPECT_EQ(peer["scan_ranges"], 360);
  EXPECT_EQ(peer["image"], (nlohmann::json{{"width", 64}, {"height", 64}, {"encoding", "mono8"}, {"step", 64}, {"bytes", 64 * 64}}));
  EXPECT_EQ(peer["tf_static"], (nlohmann::json{"base_footprint->base_link", "base_link->base_scan", "base_link->camera_link"}));
  EXPECT_EQ(peer["map"]["cells"].get<int>(), peer["map"]["width"].get<int>() * peer["map"]["height"].get<int>());
  EXPECT_NEAR(peer["map"]["resolution"].get<double>(), 0.05, 1e-7);
  EXPECT_EQ(peer["log_times_s"]["/odom"], (nlohmann::json{0.0, 20.0}));
  EXPECT_EQ(peer["log_times_s"]["/scan"], (nlohmann::json{0.0, 20.0}));
}

TEST(TrialRecording, AnIndependentReaderFindsTheRoomEventsOfTheTrial) {
  // Frontier, seed 2: the hall mapped first, then a room entered and explored within four minutes.
  const Recorded r = record_trial("rooms.mcap", 240.0, {}, {}, explorer::Condition::frontier, 2);
  ASSERT_GE(r.seen.room_events, 2);
  const nlohmann::json peer = peer_reading(r.file);
  ASSERT_TRUE(peer.is_object());
  EXPECT_TRUE(peer["errors"].empty()) << peer["errors"].dump();
  EXPECT_EQ(peer["rooms"], r.seen.rooms);
  EXPECT_EQ(peer["counts"].value("/camera/image_raw", 0), 0) << "a frontier trial's robot is blind";
  EXPECT_EQ(peer["counts"].value("/scan", 0), 1201);
}

TEST(TrialRecording, ACutShortRecordingReadsUpToItsLastCompleteChunk) {
  // A copy taken mid-trial is what a server killed then leaves: its writer never closed it.
  const fs::path copy = temp_path("cut.mcap");
  recording::RecordingOptions options;
  options.mcap.chunk_size_bytes = 64 * 1024;
  const Recorded r = record_trial("whole.mcap", 20.0, options, [&](int tick) {
    if (tick == 150) fs::copy_file(temp_path("whole.mcap"), copy, fs::copy_options::overwrite_existing);
  });
  try {
    mcap::Reader unread(copy.string());
    FAIL() << "a file without its summary was read as complete";
  } catch (const mcap::McapError& e) {
    EXPECT_NE(std::string(e.what()).find("cut short"), std::string::npos) << e.what();
  }
  const mcap::Reader reader(copy.string(), {.allow_truncated = true});
  EXPECT_FALSE(reader.indexed());
  EXPECT_FALSE(reader.truncation().empty());
  std::uint64_t messages = 0, latest = 0;
  reader.for_each_message([&](const mcap::Message& m) {
    ++messages;
    latest = std::max(latest, m.log_time_ns);
  });
  EXPECT_GT(messages, 100u);
  EXPECT_LE(latest, std::uint64_t(15e9));  // nothing after the copy was taken
  // The bag reader reads what there is and says why it stops.
  const ros2::BagFrames frames = ros2::read_camera_frames(copy.string(), "", 64, 64, 1);
  EXPECT_GT(frames.frames.size(), 10u);
  EXPECT_LE(frames.frames.size(), 151u);
  EXPECT_FALSE(frames.truncation.empty());
  ASSERT_TRUE(r.summary.error.empty());
}

/// Writes an MCAP with one channel per (topic, schema name) and one message each.
void write_bag(const fs::path& file, const std::vector<std::pair<std::string, std::string>>& channels) {
  mcap::Writer writer(file.string());
  const std::vector<std::uint8_t> bytes = {0, 1, 0, 0, 0, 0, 0, 0};
  for (const auto& [topic, schema] : channels) {
    const std::uint16_t s = writer.add_schema(schema, "ros2msg", std::vector<std::uint8_t>{'x'});
    writer.write(writer.add_channel(s, topic, "cdr"), 0, 0, bytes);
  }
  writer.close();
}

template <typename F>
std::string refusal(F&& f, const std::string& field) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    return e.reason();
  }
  ADD_FAILURE() << "not refused";
  return "";
}

TEST(BagFrames, RefusesWhatIsNotACameraTopicNamingTheProblem) {
  const fs::path no_camera = temp_path("no_camera.mcap");
  write_bag(no_camera, {{"/scan", "sensor_msgs/msg/LaserScan"}});
  EXPECT_EQ(refusal([&] { ros2::read_camera_frames(no_camera.string(), "", 64, 64, 1); }, "mcap"),
            no_camera.string() +
                " has no camera topic (sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage); its topics: /scan "
                "(sensor_msgs/msg/LaserScan)");
  EXPECT_EQ(refusal([&] { ros2::read_camera_frames(no_camera.string(), "/camera/image_raw", 64, 64, 1); }, "topic"),
            "'/camera/image_raw' is not a topic of " + no_camera.string() + "; its topics: /scan (sensor_msgs/msg/LaserScan)");

  const fs::path unknown = temp_path("unknown.mcap");
  write_bag(unknown, {{"/camera", "acme_msgs/msg/Frame"}});
  EXPECT_EQ(refusal([&] { ros2::read_camera_frames(unknown.string(), "/camera", 64, 64, 1); }, "topic"),
            "/camera has schema 'acme_msgs/msg/Frame', not sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage");

  const fs::path two = temp_path("two.mcap");
  write_bag(two, {{"/left", "sensor_msgs/msg/Image"}, {"/right", "sensor_msgs/msg/CompressedImage"}});
  EXPECT_EQ(refusal([&] { ros2::read_camera_frames(two.string(), "", 64, 64, 1); }, "topic"),
            two.string() + " has several camera topics (/left, /right): name one");

  const fs::path text = temp_path("not.mcap");
  std::ofstream(text) << "not an mcap file at all\n";
  const std::string why = refusal([&] { ros2::read_camera_frames(text.string(), "", 64, 64, 1); }, "mcap");
  EXPECT_NE(why.find("not an MCAP file"), std::string::npos) << why;

  // An image message whose bytes are not an Image is counted, not read.
  const ros2::BagFrames skipped = ros2::read_camera_frames(two.string(), "/left", 64, 64, 1);
  EXPECT_EQ(skipped.frames.size(), 0u);
  EXPECT_EQ(skipped.skipped, 1u);
}

TEST(TrialRecording, VemxMemoryEvalOnTheRecordingReproducesTheTrialsSsim) {
  const Recorded& r = twenty_seconds();
  const fs::path csv = temp_path("eval.csv");
  const std::string command = std::string(VEMX_MEMORY_BIN) + " eval --model " + VEMX_SHIPPED_MODELS_DIR + "/baseline-convlstm.pt --mcap " +
                              r.file.string() + " --csv " + csv.string() + " > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "window,first_frame,last_frame,ssim,t_s");
  std::map<int, std::pair<double, double>> by_last_frame;  // ssim, t_s
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string window, first, last, ssim, t;
    std::getline(fields, window, ',');
    std::getline(fields, first, ',');
    std::getline(fields, last, ',');
    std::getline(fields, ssim, ',');
    std::getline(fields, t, ',');
    by_last_frame[std::stoi(last)] = {std::stod(ssim), std::stod(t)};
  }
  EXPECT_EQ(by_last_frame.size(), 201u - 9u);  // every 10-frame window of the 201 frames
  ASSERT_EQ(r.seen.ssim.size(), 96u);
  for (const auto& [tick, ssim] : r.seen.ssim) {
    ASSERT_TRUE(by_last_frame.count(tick)) << "no window ends at frame " << tick;
    EXPECT_NEAR(by_last_frame[tick].first, ssim, 1e-4) << "tick " << tick;
    EXPECT_NEAR(by_last_frame[tick].second, tick * 0.1, 1e-6) << "tick " << tick;
  }
}

}  // namespace
}  // namespace vemx
