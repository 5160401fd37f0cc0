#pragma once
// One trial: a robot, the exploration controller (and, for the curiosity conditions, the episodic
// memory) in the closed loop of DESIGN.md, ticking at tick_hz (10 Hz) of robot time until the time limit, the end
// of exploration, a stop request or getting stuck.

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "vemx/common/robot_kinds.hpp"
#include "vemx/explorer/events.hpp"
#include "vemx/explorer/report.hpp"
#include "vemx/explorer/rooms.hpp"
#include "vemx/explorer/visual_memory.hpp"
#include "vemx/fields/fields.hpp"
#include "vemx/planner/curiosity.hpp"
#include "vemx/planner/exploration.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::explorer {

class AsyncScorer;

enum class Condition { frontier, vae, lstm_inference, lstm_learning };
const char* to_string(Condition condition);
std::optional<Condition> condition_from_string(const std::string& name);

/// Which robot a trial drives: a host's kind and, for a real robot, where it is and what the building's
/// rooms are. Not settings: a trial's request names them, as it names the world.
struct RobotTarget {
  std::string kind{kSimRobot};  ///< one of vemx::kRobotKinds
  int domain_id = -1;           ///< ros2: the DDS domain; -1: the host's default
  std::string ros_namespace;    ///< ros2: the robot's namespace
  /// ros2: the rooms of a rooms file (rooms_file.hpp); none: the report has no rooms and says so.
  std::optional<std::vector<RoomInfo>> rooms;
  /// The host's own settings for this trial ("robot.sensor_timeout_s" -> "2"), checked by the host.
  std::map<std::string, std::string> options;
};

/// The prefix of a trial option that is a robot host's setting (RobotTarget::options): "robot.sensor_timeout_s".
inline constexpr const char* kRobotOptionPrefix = "robot.";

struct TrialConfig {
  std::string world = "eight_rooms";  ///< recorded in the report; a label of the building for a real robot
  RobotTarget robot;
  Condition condition = Condition::frontier;
  std::uint64_t seed = 0;
  double duration_s = 12.0 * 60.0;  ///< the paper's 12 minutes of robot time
  /// Control and sensing rate: each tick advances the robot 1 / tick_hz s (the simulator's physics keeps its own
  /// substeps, at most one behind), the time limit and the report's times are robot time, and the rates the
  /// planner keeps (map updates, replans, time series) are in robot time too; the memory takes a frame a tick,
  /// so memory.score_every_ticks and a clip's span count ticks.
  double tick_hz = 10.0;
  double time_series_hz = 1.0;  ///< report time series rate
  RoomRuleConfig room_rule;
  planner::ExplorationConfig exploration;
  VisualMemoryConfig memory;
  planner::CuriosityConfig curiosity;
  /// Where the camera sits ahead of the robot's centre, for attributing what it saw (TurtleBot3: 0.1 m).
  double camera_forward_m = 0.1;
  /// Each frame's SSIM is attributed to where the camera was when that frame was taken (a clip spans a
  /// second: its mean, put at the newest frame's pose, would paint a room's anomaly onto the view the robot
  /// turned to after it). false: the clip's mean at the newest frame's pose.
  bool attribute_each_frame = true;
  /// Each view ray takes the SSIM of the image column it looks along (the SSIM map's mean down that column),
  /// so a frame with an anomaly at one side lowers the places on that side only. false: the frame's SSIM along
  /// every ray.
  bool attribute_by_direction = false;
  /// Record the trial as an MCAP file of ROS 2 topics (recording/): its host attaches the recorder and keeps
  /// the file (vemx-server: the trial store; vemx-explore: --record FILE). Off unless asked for: a 12-minute
  /// lstm-inference trial's recording is about 8 MB.
  bool record = false;

  /// The trial settings (DESIGN.md §5; settings.hpp gives each its dotted name, "exploration.map.resolution_m"):
  /// the one list that the settings table, validate(), the server's YAML and --print-config and the
  /// report's settings are derived from. world, condition, seed and duration_s are not settings: a trial's
  /// request names them. Cross-field rules are in validate().
  static constexpr auto fields() {
    using S = TrialConfig;
    using namespace vemx::fields;
    return std::tuple{
        number("tick_hz", &S::tick_hz, "Hz", closed(1, 1000), "control and sensing rate"),
        number("time_series_hz", &S::time_series_hz, "Hz", positive(), "report time series rate, at most tick_hz"),
        section("room_rule", &S::room_rule, "when a room counts as explored"),
        section("exploration", &S::exploration, "the frontier explorer"),
        section("memory", &S::memory, "the episodic memory (memory conditions)"),
        section("curiosity", &S::curiosity, "how the SSIM lowers frontier costs (memory conditions)"),
        number("camera_forward_m", &S::camera_forward_m, "m", any().finite_only(), "the camera's distance ahead of the robot's centre"),
        flag("attribute_each_frame", &S::attribute_each_frame, "each frame's SSIM to where it was taken; false: the clip's mean"),
        flag("attribute_by_direction", &S::attribute_by_direction,
             "each view ray takes the SSIM of the image column it looks along; false: the frame's SSIM along every ray"),
        flag("record", &S::record, "record the trial as an MCAP file of ROS 2 topics, kept with its report"),
    };
  }
};

/// The architecture a condition's model must have: "convlstm", "vae", or empty for frontier.
std::string architecture_for(Condition condition);
/// The tag of an architecture's default checkpoint (its role): "baseline-convlstm", "baseline-vae"; also
/// the name of the shipped checkpoint file.
inline std::string role_tag(const std::string& architecture) { return "baseline-" + architecture; }

/// Attributes a scored clip to what the camera saw: with `each_frame`, frame i's SSIM (oldest first) to the
/// camera's pose when frame i was taken (the last frame_ssim.size() of `camera_poses`, oldest first);
/// otherwise, or when fewer poses are known, the clip's SSIM to the newest pose.
void attribute(planner::CuriosityField& field, double clip_ssim, const std::vector<double>& frame_ssim, const std::deque<robot::Pose2>& camera_poses,
               const planner::OccupancyGrid& walls, double t_s, bool each_frame);
/// The camera poses of a window's frames (oldest first) up to the newest frame its score covers: all of them
/// for the reconstruction score, all but the newest `scored_frame` for the lagged one (whose pair ends at the
/// frame it reconstructs). attribute() gives the score's frames the last of these. Throws
/// std::invalid_argument when no pose would be left.
std::deque<robot::Pose2> scored_poses(const std::deque<robot::Pose2>& window_poses, const memory::NoveltyScoreConfig& score);
/// The same by direction: `frame_columns` are each frame's SSIM down the columns of its cropped region
/// (memory::ClipScore::frame_columns, oldest first) of `image_width`-pixel frames, and each ray of a view
/// takes the column it looks along (ray_ssim). Without `each_frame` (or poses for every frame) the frames'
/// mean columns go to the newest pose.
void attribute_by_direction(planner::CuriosityField& field, const std::vector<std::vector<double>>& frame_columns, int image_width,
                            const std::deque<robot::Pose2>& camera_poses, const planner::OccupancyGrid& walls, double t_s, bool each_frame);
/// The SSIM each of `rays` view rays takes from a frame's column profile (memory::SsimProfile::columns, left
/// to right, centred in an `image_width`-pixel pinhole image of horizontal field of view `hfov_rad`), in the
/// rays' order (planner::CuriosityField::record: from the view's right edge to its left): the column the
/// ray's direction projects into, the outermost profile column for rays beyond it.
std::vector<double> ray_ssim(const std::vector<double>& columns, int image_width, double hfov_rad, int rays);

/// Validates a configuration; throws std::invalid_argument naming the field.
void validate(const TrialConfig& config);

/// What an lstm-learning trial's learner has become, for whoever keeps its memory beyond the trial (the
/// server's named memories).
struct LearnerCommit {
  std::vector<char> weights;  ///< the learner's, as a weights archive
  std::uint64_t steps = 0;    ///< learning steps this trial has taken so far, one clip each
  double t_s = 0.0;           ///< robot time since the start
  int tick = 0;
  bool final = false;  ///< the trial's end
};
/// Takes a commit on the trial's thread; it must not throw (a failure is the keeper's to report).
using LearnerSink = std::function<void(const LearnerCommit&)>;

class Trial {
 public:
  /// The robot and the observers must outlive the trial. The curiosity conditions need the model (of
  /// architecture_for(condition)); frontier takes none. lstm-learning takes baseline clips: at least
  /// memory.forgetting_clips held-out ones and memory.rehearsal_clips rehearsal ones (the first that many
  /// are used); the other conditions take none. Throws std::invalid_argument otherwise, or when the
  /// checkpoint does not load.
  Trial(TrialConfig config, robot::Robot& robot, std::vector<RoomInfo> rooms, std::optional<ModelCheckpoint> model = std::nullopt,
        BaselineClips baseline = {});
  ~Trial();

  void add_observer(TrialObserver* observer) { observers_.push_back(observer); }
  /// Where the rooms came from, for the report (the host says: "world eight_rooms", "rooms file", "none: ...").
  void set_rooms_source(std::string source) { rooms_source_ = std::move(source); }
  /// Runs to the end on the calling thread and returns the report.
  TrialReport run();
  /// Asks a running trial to end at its next tick (from any thread); it ends as `stopped`, or as
  /// `interrupted` when its host is shutting down.
  enum class StopReason { none, stopped, interrupted };
  void request_stop(StopReason why = StopReason::stopped) { stop_requested_ = why; }
  const planner::ExplorationController& controller() const { return controller_; }
  /// Replaces the memory's weights at the next tick (from any thread); the report records when. Throws
  /// std::invalid_argument, changing nothing, for a frontier trial or a checkpoint that does not fit.
  void swap_model(ModelCheckpoint checkpoint);
  /// lstm-learning: hands the learner's weights to `sink` every memory.commit_every_steps learning steps
  /// and, when it learnt since, at the end. Set before run(). Throws std::logic_error for another condition.
  void set_learner_sink(LearnerSink sink);

 private:
  /// One run's state: the report being filled, the room tracker, the running totals and the current tick.
  struct Run;
  /// The report's header: condition, world, seed, rooms, model, every setting's value.
  void start_report(Run& run);
  // The steps of a tick, in the order run() takes them (DESIGN.md §3).
  /// A hot swap asked for: the memory loads it (a ModelSwapEvent).
  void apply_pending_swap(Run& run);
  /// Tick 0 only: the start pose and the first forgetting sample.
  void record_start(Run& run);
  /// The path and its length; a PoseEvent, and a BumpEvent when the bump count rose.
  void record_pose(Run& run);
  /// Memory conditions with a camera frame: the frame into the memory; a scored clip to the curiosity field,
  /// the room's SSIM samples, an SsimEvent and a FramesEvent.
  void score_memory(Run& run);
  /// A scored clip: to the curiosity field (each frame at `camera_poses`), the room's SSIM samples, an
  /// SsimEvent and a FramesEvent.
  void use_score(Run& run, const MemoryScore& score, const std::deque<robot::Pose2>& window_poses);
  /// RoomEvents; lstm-learning measures forgetting on leaving a room.
  void track_rooms(Run& run);
  void sample_time_series(Run& run);
  /// The time limit reached or a stop requested: sets the end reason and says so.
  bool should_stop(Run& run);
  /// The controller's tick, its command sent, and its events (CoverageEvent, FrontiersEvent, GoalEvent); false
  /// once exploration has ended (explored or stuck), the end reason set. A wall-clock robot gets its command
  /// before the scan is mapped and the plan redone (ExplorationController::steer, plan).
  bool control(Run& run);
  /// Explored or stuck: nothing more to command.
  bool exploration_over() const;
  /// The robot held still: the navigator's running goal cancelled, or a zero velocity.
  void stop_robot(Run& run);
  /// True while the robot says exploration is paused: the robot is held still at the pause's first tick,
  /// and the pause recorded; the controller takes up its goal again at the first tick after.
  bool hold_while_paused(Run& run);
  /// A navigator's robot: the controller's goal sent when it changed or the last one is over, the running
  /// goal cancelled when there is none.
  void drive_navigator(Run& run, robot::Navigator& navigator, const planner::ExplorationStep& step);
  /// lstm-learning with a sink: the learner's weights to it when a commit is due (`final`: at the end, when
  /// it learnt since the last).
  void commit_learner(Run& run, bool final);
  /// The final map and the summary; the EndEvent.
  void finish_report(Run& run);
  /// lstm-learning: the learner's SSIM on the held-out clips, at the start or after leaving a room.
  void measure_forgetting(Run& run, const std::optional<std::string>& after_room);
  void emit(int tick, double t_s, decltype(TrialEvent::body) body);

  TrialConfig config_;
  robot::Robot& robot_;
  std::vector<RoomInfo> rooms_;
  std::string rooms_source_;
  planner::ExplorationController controller_;
  std::vector<TrialObserver*> observers_;
  std::atomic<StopReason> stop_requested_{StopReason::none};
  std::unique_ptr<VisualMemory> memory_;
  std::unique_ptr<AsyncScorer> scorer_;  ///< wall-clock robots: the memory's own thread, while run() runs
  std::vector<memory::Clip> held_out_;   ///< lstm-learning: measures forgetting
  std::unique_ptr<planner::CuriosityField> curiosity_;
  std::mutex swap_mutex_;
  std::optional<ModelCheckpoint> pending_swap_;
  LearnerSink learner_sink_;
  std::uint64_t committed_steps_ = 0;  ///< the learning steps of the last commit
};

}  // namespace vemx::explorer
