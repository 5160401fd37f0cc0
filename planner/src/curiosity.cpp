#include "vemx/planner/curiosity.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_set>

namespace vemx::planner {

const char* to_string(CuriosityMode mode) { return fields::name_of(kCuriosityModes, mode); }

CuriosityMode curiosity_mode_from_string(const std::string& name) {
  if (const auto mode = fields::value_of(kCuriosityModes, name)) return *mode;
  throw std::invalid_argument("curiosity.mode: '" + name + "' is neither paper nor reference");
}

const char* to_string(PlaceStatistic statistic) { return fields::name_of(kPlaceStatistics, statistic); }

PlaceStatistic place_statistic_from_string(const std::string& name) {
  if (const auto statistic = fields::value_of(kPlaceStatistics, name)) return *statistic;
  throw std::invalid_argument("curiosity.place_statistic: '" + name + "' is none of lowest, newest, mean");
}

void validate(const CuriosityConfig& c) { fields::check(c, "curiosity."); }  // every range, from CuriosityConfig::fields()

CuriosityField::CuriosityField(CuriosityConfig config) : config_((validate(config), config)) {}

void CuriosityField::set_ssim_threshold(double threshold) {
  CuriosityConfig changed = config_;
  changed.ssim_threshold = threshold;
  validate(changed);
  config_ = changed;
}

std::pair<int, int> CuriosityField::cell_of(Point2 p) const { return {int(std::floor(p.x / config_.cell_m)), int(std::floor(p.y / config_.cell_m))}; }

double CuriosityField::Place::value(PlaceStatistic statistic) const {
  switch (statistic) {
    case PlaceStatistic::newest:
      return newest;
    case PlaceStatistic::mean:
      return sum / views;
    case PlaceStatistic::lowest:
      break;
  }
  return lowest;
}

void CuriosityField::record(double ssim, const robot::Pose2& camera, const OccupancyGrid& grid, double t_s) {
  record(std::vector<double>(std::size_t(config_.view_rays), ssim), camera, grid, t_s);
}

void CuriosityField::record(const std::vector<double>& ray_ssim, const robot::Pose2& camera, const OccupancyGrid& grid, double t_s) {
  if (ray_ssim.size() != std::size_t(config_.view_rays))
    throw std::invalid_argument("ray_ssim: " + std::to_string(ray_ssim.size()) + " values for " + std::to_string(config_.view_rays) + " view rays");
  now_s_ = std::max(now_s_, t_s);
  ++records_;
  const double step = std::min(config_.cell_m / 2, grid.resolution_m);  // never past a wall one cell thick
  const int rays = config_.view_rays;
  for (int r = 0; r < rays; ++r) {
    const double angle = camera.yaw_rad + (rays == 1 ? 0.0 : config_.hfov_rad * (double(r) / (rays - 1) - 0.5));
    const double dx = std::cos(angle), dy = std::sin(angle), ssim = ray_ssim[std::size_t(r)];
    for (double d = 0.0; d <= config_.view_range_m; d += step) {
      const Point2 p{camera.x_m + d * dx, camera.y_m + d * dy};
      const Cell c = grid.cell_at(p);
      if (grid.contains(c) && grid.at(c) == OccupancyGrid::occupied) break;  // the wall is seen, not what is behind it
      const auto [x, y] = cell_of(p);
      Place& place = places_[key(x, y)];
      if (place.last_record == records_) {  // another ray of this view: the view counts once, with its lowest
        if (ssim < place.last_value) {
          place.sum += ssim - place.last_value;
          place.newest = ssim;
          if (ssim <= place.lowest) place.t_s = t_s;
          place.lowest = std::min(place.lowest, ssim);
          place.last_value = ssim;
        }
        continue;
      }
      if (place.views == 0 || !live(place)) place = Place{ssim, ssim, 0.0, 0, t_s, 0, ssim};
      place.last_record = records_;
      place.last_value = ssim;
      place.sum += ssim;
      ++place.views;
      place.newest = ssim;
      if (config_.place_statistic != PlaceStatistic::lowest || ssim <= place.lowest) place.t_s = t_s;
      place.lowest = std::min(place.lowest, ssim);
    }
  }
}

std::optional<double> CuriosityField::ssim_at(Point2 p) const {
  const auto [x, y] = cell_of(p);
  const auto it = places_.find(key(x, y));
  if (it == places_.end() || !live(it->second)) return std::nullopt;
  return it->second.value(config_.place_statistic);
}

std::optional<double> CuriosityField::frontier_ssim(const Frontier& frontier, const OccupancyGrid& grid) const {
  std::optional<double> lowest;
  double sum = 0.0;
  int views = 0;
  const int reach = int(std::ceil(config_.match_radius_m / config_.cell_m));
  const double r2 = config_.match_radius_m * config_.match_radius_m;
  // Up to 32 of the frontier's cells, evenly spread, stand for it; each place counts once.
  std::unordered_set<std::int64_t> counted;
  const std::size_t stride = std::max<std::size_t>(1, frontier.cells.size() / 32);
  for (std::size_t i = 0; i < frontier.cells.size(); i += stride) {
    const Point2 p = grid.center(frontier.cells[i]);
    const auto [cx, cy] = cell_of(p);
    for (int y = cy - reach; y <= cy + reach; ++y)
      for (int x = cx - reach; x <= cx + reach; ++x) {
        const double ex = (x + 0.5) * config_.cell_m - p.x, ey = (y + 0.5) * config_.cell_m - p.y;
        if (ex * ex + ey * ey > r2 && !(x == cx && y == cy)) continue;
        const auto it = places_.find(key(x, y));
        if (it == places_.end() || !live(it->second) || !counted.insert(it->first).second) continue;
        const Place& place = it->second;
        sum += place.sum;
        views += place.views;
        const double v = place.value(config_.place_statistic);
        if (!lowest || v < *lowest) lowest = v;
      }
  }
  if (config_.place_statistic == PlaceStatistic::mean && views > 0) return sum / views;
  return lowest;
}

double CuriosityField::bonus(const Frontier& frontier, const OccupancyGrid& grid, const robot::Pose2& robot_pose) const {
  const double dx = frontier.centroid.x - robot_pose.x_m, dy = frontier.centroid.y - robot_pose.y_m;
  if (std::hypot(dx, dy) > config_.reach_m) return 0.0;
  const double off_heading = std::abs(std::remainder(std::atan2(dy, dx) - robot_pose.yaw_rad, 2 * M_PI));
  if (off_heading > config_.front_half_angle_rad) return 0.0;
  const std::optional<double> ssim = frontier_ssim(frontier, grid);
  if (!ssim || *ssim >= config_.ssim_threshold) return 0.0;
  const double bonus =
      config_.mode == CuriosityMode::paper ? config_.paper_gain * (config_.ssim_threshold - *ssim) : config_.reference_gain / std::max(*ssim, 0.05);
  return config_.max_bonus > 0 ? std::min(bonus, config_.max_bonus) : bonus;
}

}  // namespace vemx::planner
