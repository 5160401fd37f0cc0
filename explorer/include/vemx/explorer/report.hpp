#pragma once
// The record of one trial: a summary, the rooms in the order they were entered, a 1 Hz time series, and
// the final map. Written as report.json (schema in explorer/report.schema.json), map.png, and the map as Nav2's
// map_saver writes it (map.pgm and map.yaml).

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "vemx/explorer/rooms.hpp"
#include "vemx/planner/grid.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::explorer {

// 2: model_id, model_swaps and per-room SSIM; 3: forgetting; 4: settings; 5: robot, rooms_source, clips_skipped;
// 6: navigation
constexpr int kReportSchemaVersion = 6;

struct TrialSummary {
  std::string condition;
  std::string world;
  std::uint64_t seed = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double path_length_m = 0.0;
  double coverage_m2 = 0.0;
  std::uint32_t bumps = 0;
  int rooms_explored = 0;
  int anomaly_rooms_explored = 0;
  std::string end_reason;  ///< time_limit, explored, stopped, stuck, interrupted
  robot::Pose2 start_pose;
  std::string model_id;  ///< the memory's checkpoint at the start; empty for frontier
  /// Clips the memory could not score because it was still busy with an earlier one: a wall-clock robot
  /// never waits for the model. Always 0 on a lockstep robot.
  int clips_skipped = 0;
};

struct RoomRecord {
  std::string id;
  std::string kind;
  bool anomalous = false;
  bool explored = false;
  double entered_s = 0.0;
  std::optional<double> explored_s;
  double time_inside_s = 0.0;
  // SSIM of the clips scored while the robot was inside (curiosity conditions).
  int ssim_samples = 0;
  std::optional<double> ssim_mean;
  std::optional<double> ssim_std;
};

/// A hot swap of the memory's weights, applied at the start of `tick`.
struct ModelSwapRecord {
  double t_s = 0.0;
  int tick = 0;
  std::string model_id;
};

/// lstm-learning: the learner's SSIM on held-out baseline clips, at the start and each time the robot left a
/// room (the paper's Figure 9: forgetting after an anomalous room, relearning after a plain one).
struct ForgettingSample {
  double t_s = 0.0;
  int tick = 0;
  std::optional<std::string> after_room;  ///< the room just left; none for the start
  std::string kind;                       ///< that room's kind
  bool anomalous = false;
  double held_out_ssim = 0.0;
};

/// How the robot was driven to its goals, and when exploration was paused from outside the trial.
struct NavigationRecord {
  /// "follower": vemx's own path follower sent velocity commands; "navigator": the robot's navigator (Nav2)
  /// drove to the goals vemx sent it.
  std::string drive = "follower";
  robot::NavigationCounts counts;  ///< the navigator's goals; all 0 with the follower
  struct Pause {
    double start_s = 0.0;
    double end_s = 0.0;  ///< the trial's end, for a pause the trial ended in
  };
  std::vector<Pause> pauses;
};

struct TimeSample {
  double t_s = 0.0;
  double x = 0.0, y = 0.0, yaw = 0.0;
  double coverage_m2 = 0.0;
  std::optional<std::string> room;
  std::optional<double> ssim;
};

struct TrialReport {
  int schema_version = kReportSchemaVersion;
  TrialSummary summary;
  std::vector<RoomRecord> rooms;
  std::vector<TimeSample> time_series;
  std::vector<ModelSwapRecord> model_swaps;
  std::vector<ForgettingSample> forgetting;  ///< lstm-learning with held-out clips; empty otherwise
  /// Every trial setting's effective value (trial_settings()'s names), so that a trial can be repeated exactly.
  std::map<std::string, std::string> settings;
  /// The robot: its kind, where it was reached, the topics it heard and their rates, what it refused.
  robot::RobotDescription robot;
  /// Where the rooms came from: "world NAME", "rooms file", or "none: ..." (a report without rooms says why).
  std::string rooms_source;
  NavigationRecord navigation;

  // Not in the JSON: what map.png is drawn from.
  planner::OccupancyGrid final_map;
  std::vector<robot::Pose2> path;  ///< every tick's pose
  std::vector<RoomInfo> room_layout;
};

nlohmann::json to_json(const TrialReport& report);
/// Reads the JSON part back; throws std::runtime_error naming the field that is missing or wrong.
TrialReport report_from_json(const nlohmann::json& json);

/// A finished trial's files: what vemx-explore writes into its --out folder and vemx-server stores with the
/// trial, byte for byte the same.
struct ReportFiles {
  std::string json;                ///< report.json: to_json(report), indented by 2, with a final newline
  std::vector<unsigned char> png;  ///< map.png: render_map_png(report)
  /// map.pgm and map.yaml, the final grid as Nav2's map_saver writes it (nav2_map.hpp; the YAML names
  /// map.pgm); both empty for a trial that ended before its first map.
  std::string pgm, yaml;
};
ReportFiles report_files(const TrialReport& report);

/// Writes report_files() into DIR: map.png, map.pgm and map.yaml (where the trial has a map), then
/// report.json, each to a temporary name first and then renamed, so that a reader never sees a half-written
/// file.
void write_report(const TrialReport& report, const std::filesystem::path& dir);
/// The final occupancy map (free, occupied, unknown) with the path coloured by time (blue to red), start and
/// end marked and the rooms outlined and labelled by kind, drawn as a figure (map_figure.hpp): axes in
/// metres, the origin, a legend, the time's colour scale and a scale bar. 2 pixels per grid cell.
std::vector<unsigned char> render_map_png(const TrialReport& report);

}  // namespace vemx::explorer
