#include "vemx/recording/trial_recording.hpp"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "vemx/common/errors.hpp"

namespace vemx::recording {

RecordingOptions recording_options(const explorer::TrialConfig& config) {
  RecordingOptions options;
  options.frames.camera_forward_m = config.camera_forward_m;
  return options;
}

namespace {
std::unique_ptr<mcap::Writer> open_writer(const std::string& path, const mcap::WriterOptions& options) {
  try {
    return std::make_unique<mcap::Writer>(path, options);
  } catch (const mcap::McapError& e) {
    throw FailedPrecondition(std::string("record: cannot record: ") + e.what());
  }
}

const char* to_string(explorer::RoomEvent::What what) {
  switch (what) {
    case explorer::RoomEvent::What::entered:
      return "entered";
    case explorer::RoomEvent::What::left:
      return "left";
    case explorer::RoomEvent::What::explored:
      return "explored";
  }
  return "";
}
}  // namespace

TrialRecording::TrialRecording(const std::string& path, RecordingOptions options)
    : options_(std::move(options)),
      path_(path),
      writer_(open_writer(path, options_.mcap)),
      recorder_(std::make_unique<ros2::McapRecorder>(*writer_, options_.frames)),
      feed_(*recorder_, options_.view),
      scan_due_(1.0 / options_.scan_hz) {}

TrialRecording::~TrialRecording() {
  try {
    finish();
  } catch (...) {  // a destructor never throws; finish() itself guards its writes
  }
}

template <typename F>
void TrialRecording::guarded(F&& write) {
  if (!error_.empty() || finished_) return;
  try {
    write();
  } catch (const std::exception& e) {
    error_ = e.what();
    spdlog::warn("recording {}: stopped: {}", path_, error_);
  }
}

void TrialRecording::attach(const explorer::Trial& trial) { feed_.attach(trial); }

void TrialRecording::on_observation(int /*tick*/, double t_s, const robot::Observation& obs) {
  guarded([&] {
    if (!clock0_) {
      clock0_ = obs.stamp_s - t_s;
      recorder_->set_time(obs.stamp_s);
      recorder_->record_static_transforms();
    }
    recorder_->set_time(obs.stamp_s);
    recorder_->record_odometry(obs.odom_pose, obs.twist);
    if (!obs.scan.ranges_m.empty() && scan_due_.due(t_s)) recorder_->record_scan(obs.scan);
    if (!obs.image.pixels.empty()) recorder_->record_image(obs.image);
  });
}

void TrialRecording::on_event(const explorer::TrialEvent& event) {
  if (!clock0_) return;  // nothing happens before the first observation
  guarded([&] {
    recorder_->set_time(*clock0_ + event.t_s);
    if (const auto* room = std::get_if<explorer::RoomEvent>(&event.body)) {
      const nlohmann::json line = {{"event", to_string(room->what)}, {"room", room->room_id}, {"kind", room->kind},
                                   {"anomalous", room->anomalous},   {"t_s", event.t_s},      {"tick", event.tick}};
      recorder_->record_room_event(line.dump());
    } else {
      feed_.on_event(event);
    }
  });
}

RecordingSummary TrialRecording::finish() {
  if (finished_) return *finished_;
  RecordingSummary s;
  s.path = path_;
  guarded([&] { writer_->close(); });
  s.error = error_;
  s.bytes = writer_->bytes_written();
  s.messages = recorder_->message_counts();
  finished_ = s;
  return s;
}

}  // namespace vemx::recording
