#pragma once
// A trial recorded as an MCAP file of ROS 2 topics (ros2::McapRecorder): the robot's sensors as it gave them
// (/scan at the LDS-01's 5 Hz, /odom and /tf at each tick, the camera frame the memory took at each tick,
// /tf_static once), vemx's view (ViewFeed) and the room events, all at robot time. A host attaches it to a
// trial whose settings ask for it (TrialConfig::record) and finishes it after the trial has run.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "vemx/explorer/robot_host.hpp"
#include "vemx/recording/view_feed.hpp"
#include "vemx/ros2_backend/recorder.hpp"

namespace vemx::recording {

struct RecordingOptions {
  double scan_hz = 5.0;            ///< TurtleBot3's LDS-01 turns at 5 Hz (a simulated robot scans at every tick)
  ViewRates view{1.0, 5.0, 0.05};  ///< the path every 5 s: it grows all trial, and /tf has every pose
  ros2::RecordingFrames frames;
  mcap::WriterOptions mcap;
};

/// The options a trial of `config` is recorded with: the defaults, the camera where the trial puts it.
RecordingOptions recording_options(const explorer::TrialConfig& config);

/// What a finished recording holds.
struct RecordingSummary {
  std::string path;
  std::uint64_t bytes = 0;
  std::map<std::string, std::uint64_t> messages;  ///< by topic
  std::string error;                              ///< why the recording stopped early (a write failed), or empty
};

class TrialRecording final : public explorer::HostedView {
 public:
  /// Creates (or truncates) the file at `path`; throws vemx::FailedPrecondition ("record: cannot record: ...") when it cannot.
  explicit TrialRecording(const std::string& path, RecordingOptions options = {});
  ~TrialRecording() override;

  void attach(const explorer::Trial& trial) override;
  void on_observation(int tick, double t_s, const robot::Observation& obs) override;
  void on_event(const explorer::TrialEvent& event) override;
  /// Writes the summary and the indexes and closes the file (once; again returns the same).
  RecordingSummary finish();

 private:
  /// Runs a write; a failure (a full disk) stops the recording, never the trial.
  template <typename F>
  void guarded(F&& write);

  RecordingOptions options_;
  std::string path_;
  std::unique_ptr<mcap::Writer> writer_;
  std::unique_ptr<ros2::McapRecorder> recorder_;
  ViewFeed feed_;
  std::optional<double> clock0_;  ///< the robot's clock at the first observation
  Periodic scan_due_;
  std::optional<RecordingSummary> finished_;
  std::string error_;
};

}  // namespace vemx::recording
