#pragma once
// Curiosity in the frontier cost: each SSIM sample of the episodic memory is attributed to what the camera
// saw when its clip was taken (rays across the camera's field of view over the occupancy grid, stopped by
// walls, up to a range), and a frontier lying in a region seen with an SSIM below the threshold gets a
// bonus that lowers its cost. As in the paper only frontiers in front of the robot and near it are
// augmented, and the bonus only re-orders frontiers: coverage stays in the cost, so endless change (a noisy
// TV) cannot hold the robot once its region has no frontier left.
//  - paper mode (the paper's text, the default): bonus = paper_gain * (threshold - ssim)
//  - reference mode (the paper's code): bonus = reference_gain / ssim, for ssim < threshold

#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <unordered_map>

#include "vemx/fields/fields.hpp"
#include "vemx/planner/frontier.hpp"
#include "vemx/planner/grid.hpp"
#include "vemx/robot/robot.hpp"

namespace vemx::planner {

enum class CuriosityMode { paper, reference };
inline constexpr fields::Choice<CuriosityMode> kCuriosityModes[] = {{CuriosityMode::paper, "paper"}, {CuriosityMode::reference, "reference"}};
const char* to_string(CuriosityMode mode);
/// "paper" or "reference"; throws std::invalid_argument otherwise.
CuriosityMode curiosity_mode_from_string(const std::string& name);

/// What SSIM a place stands for when several views saw it.
///  - lowest: its most novel live view (one low sample marks it);
///  - newest: its latest view;
///  - mean: the mean of its views since it was last seen within the lifetime, and a frontier takes the mean
///    over the places near it, weighted by views: a place is judged by how it usually looks, so one noisy
///    clip (a turn, a wall filling the frame) cannot mark a familiar place novel.
enum class PlaceStatistic { lowest, newest, mean };
inline constexpr fields::Choice<PlaceStatistic> kPlaceStatistics[] = {
    {PlaceStatistic::lowest, "lowest"}, {PlaceStatistic::newest, "newest"}, {PlaceStatistic::mean, "mean"}};
const char* to_string(PlaceStatistic statistic);
/// "lowest", "newest" or "mean"; throws std::invalid_argument otherwise.
PlaceStatistic place_statistic_from_string(const std::string& name);

struct CuriosityConfig {
  CuriosityMode mode = CuriosityMode::paper;
  /// Below it a view is novel (the paper's code: 0.84-0.86). 0.92 was chosen on the tuning seeds 101-110 for
  /// the shipped ConvLSTM, whose plain rooms score 0.95 +- 0.03 in the eight-room world.
  double ssim_threshold = 0.92;
  /// paper mode: cost units per unit of SSIM below the threshold (explore_lite's cost scale: 0.15 per metre
  /// of travel, -1 per metre of frontier). 300 (tuned on seeds 101-110): a view 0.1 below the threshold
  /// takes 30 off a cost, enough to beat the frontier size differences of 10-20 between doorways.
  double paper_gain = 300.0;
  double reference_gain = 10.0;  ///< reference mode: the paper's code's 10 / SSIM
  double view_range_m = 5.0;     ///< samples are attributed along the view up to this far
  double hfov_rad = 1.0856;      ///< the camera's horizontal field of view (TurtleBot3)
  int view_rays = 24;            ///< rays across the field of view
  double cell_m = 0.25;          ///< attribution cells
  double match_radius_m = 0.5;   ///< a frontier takes the lowest SSIM attributed this close to one of its cells
  /// Only frontiers within this angle of the robot's heading are augmented. The paper's fork augments those
  /// in front only, because its late SSIM could only be pinned on what the robot faced; vemx attributes each
  /// sample to what the camera saw when its clip was taken, so a doorway seen novel stays novel when the robot
  /// turns away. pi (every frontier, chosen on the tuning seeds 101-110 with the three settings below).
  double front_half_angle_rad = 3.1416;
  /// Only frontiers this near the robot (straight line) are augmented (the paper's "near the robot"): 12 m,
  /// across the hall to the doorways of the far rooms, so that a robot leaving an anomalous room is drawn to
  /// the next anomalous doorway it saw rather than into the plain room next door, whose doorway is 3 to 5 m
  /// away while the next anomalous one is 8 m.
  double reach_m = 12.0;
  /// Samples older than this no longer count. 720 s, a whole trial: a doorway seen novel from the hall at
  /// the start is still novel when the robot comes out of the room it chose first.
  double sample_lifetime_s = 720.0;
  /// How a place's views combine (see PlaceStatistic). mean: over a whole trial a place is seen many times,
  /// and the lowest of them marks nearly every place novel once (plain rooms score 0.95 +- 0.03).
  PlaceStatistic place_statistic = PlaceStatistic::mean;
  /// The most a bonus may take off a cost: inside an anomalous room every frontier is seen as novel, and an
  /// unbounded bonus would hold the robot there until the room's last corner is mapped. 0: no cap.
  double max_bonus = 0.0;

  /// The settable fields (DESIGN.md §5), each under "curiosity." in a trial's settings.
  static constexpr auto fields() {
    using S = CuriosityConfig;
    using namespace vemx::fields;
    return std::tuple{
        choice("mode", &S::mode, kCuriosityModes, "paper: paper_gain * (threshold - ssim); reference: reference_gain / ssim"),
        number("ssim_threshold", &S::ssim_threshold, "", open_closed(0, 1), "below it a view is novel"),
        number("paper_gain", &S::paper_gain, "", non_negative().finite_only(), "paper mode: cost units per unit of SSIM below the threshold"),
        number("reference_gain", &S::reference_gain, "", non_negative().finite_only(), "reference mode: the numerator of gain / ssim"),
        number("view_range_m", &S::view_range_m, "m", open_closed(0, 100), "samples are attributed along the view up to this far"),
        number("hfov_rad", &S::hfov_rad, "rad", open(0, 6.3).shown_as("(0, 2 pi)"), "the camera's horizontal field of view"),
        number("view_rays", &S::view_rays, "", closed(1, 1000), "rays cast across the field of view"),
        number("cell_m", &S::cell_m, "m", closed(0.01, 5), "size of the attribution cells"),
        number("match_radius_m", &S::match_radius_m, "m", closed(0, 10), "a frontier takes the SSIM attributed this close to its cells"),
        number("front_half_angle_rad", &S::front_half_angle_rad, "rad", open_closed(0, 3.1416).shown_as("(0, pi]"),
               "only frontiers this near the heading get a bonus"),
        number("reach_m", &S::reach_m, "m", closed(0, 1000), "only frontiers this near the robot get a bonus"),
        number("sample_lifetime_s", &S::sample_lifetime_s, "s", positive(), "older samples no longer count"),
        choice("place_statistic", &S::place_statistic, kPlaceStatistics, "what a place seen by several views stands for"),
        number("max_bonus", &S::max_bonus, "", non_negative().finite_only().with_note("0: no cap"), "the most a bonus may take off a cost"),
    };
  }
};

/// Checks every field's range (CuriosityConfig::fields()); throws std::invalid_argument naming the field
/// as a trial setting ("curiosity.ssim_threshold: must be in (0, 1]").
void validate(const CuriosityConfig& config);

class CuriosityField final : public FrontierBonus {
 public:
  explicit CuriosityField(CuriosityConfig config);

  /// Attributes one SSIM sample, taken at `t_s` from `camera` (the camera's pose when the clip's newest
  /// frame was taken), to the cells the camera saw: rays stop at occupied cells of `grid`.
  void record(double ssim, const robot::Pose2& camera, const OccupancyGrid& grid, double t_s);
  /// The same with an SSIM per ray (view_rays of them, in the rays' order: ray r looks along camera yaw +
  /// hfov (r / (view_rays - 1) - 0.5), from the view's right edge to its left): each ray's cells get its own.
  /// A place that several rays of one view cross stands for the lowest of them. Throws
  /// std::invalid_argument on another count.
  void record(const std::vector<double>& ray_ssim, const robot::Pose2& camera, const OccupancyGrid& grid, double t_s);
  /// The robot time that sample lifetimes are measured against.
  void set_time(double t_s) { now_s_ = t_s; }
  /// The live SSIM of the cell holding `p`, by the place statistic.
  std::optional<double> ssim_at(Point2 p) const;
  /// The live SSIM near the frontier's cells: the lowest place's (lowest, newest), or the view-weighted mean
  /// of the places (mean).
  std::optional<double> frontier_ssim(const Frontier& frontier, const OccupancyGrid& grid) const;
  double bonus(const Frontier& frontier, const OccupancyGrid& grid, const robot::Pose2& robot_pose) const override;
  const CuriosityConfig& config() const { return config_; }
  /// A new threshold (a model swapped in with its own); throws std::invalid_argument outside (0, 1].
  void set_ssim_threshold(double threshold);

 private:
  struct Place {
    double lowest = 1.0, newest = 1.0, sum = 0.0;
    int views = 0;
    double t_s = 0.0;               ///< the newest view's time (the lowest's, for lowest)
    std::uint64_t last_record = 0;  ///< so that one clip counts once per place
    double last_value = 1.0;        ///< what the last record gave it
    double value(PlaceStatistic statistic) const;
  };
  bool live(const Place& place) const { return now_s_ - place.t_s <= config_.sample_lifetime_s; }
  static std::int64_t key(int x, int y) { return (std::int64_t(x) << 32) ^ std::uint32_t(y); }
  std::pair<int, int> cell_of(Point2 p) const;

  CuriosityConfig config_;
  std::unordered_map<std::int64_t, Place> places_;
  double now_s_ = 0.0;
  std::uint64_t records_ = 0;
};

}  // namespace vemx::planner
