#include "vemx/recording/view_feed.hpp"

#include <cmath>

namespace vemx::recording {

namespace {
/// Whether a periodic output is due at `t_s` (from a quarter of a 10 Hz tick early, as a lockstep robot's
/// stamps carry rounding), and the next time it is due.
bool due(double t_s, double period_s, double& next_s) {
  if (t_s < next_s - 0.025) return false;
  next_s = std::max(next_s + period_s, t_s + period_s - 0.025);
  return true;
}
}  // namespace

void ViewFeed::on_event(const explorer::TrialEvent& event) {
  if (const auto* pose = std::get_if<explorer::PoseEvent>(&event.body)) {
    if (path_.empty() || std::hypot(pose->pose.x_m - path_.back().x_m, pose->pose.y_m - path_.back().y_m) >= rates_.path_spacing_m)
      path_.push_back(pose->pose);
    if (due(event.t_s, rates_.path_period_s, next_path_s_)) publisher_.publish_path(path_);
    if (trial_ && due(event.t_s, rates_.map_period_s, next_map_s_)) {
      const planner::OccupancyGrid& grid = trial_->controller().grid();
      publisher_.publish_map({grid.resolution_m, grid.width, grid.height, grid.origin.x, grid.origin.y, grid.cells});
    }
  } else if (std::holds_alternative<explorer::FrontiersEvent>(event.body) && trial_) {
    std::vector<ros2::FrontierView> frontiers;
    for (const planner::Frontier& f : trial_->controller().frontiers()) frontiers.push_back({f.centroid.x, f.centroid.y, f.cost, f.curiosity_bonus});
    publisher_.publish_frontiers(frontiers);
  } else if (const auto* goal = std::get_if<explorer::GoalEvent>(&event.body)) {
    publisher_.publish_goal({goal->goal.x, goal->goal.y, 0.0});
  } else if (const auto* ssim = std::get_if<explorer::SsimEvent>(&event.body)) {
    publisher_.publish_ssim(ssim->ssim);
  }
}

}  // namespace vemx::recording
