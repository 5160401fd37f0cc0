#include "vemx/recording/view_feed.hpp"

#include <cmath>

namespace vemx::recording {

void ViewFeed::on_event(const explorer::TrialEvent& event) {
  if (const auto* pose = std::get_if<explorer::PoseEvent>(&event.body)) {
    if (path_.empty() || std::hypot(pose->pose.x_m - path_.back().x_m, pose->pose.y_m - path_.back().y_m) >= rates_.path_spacing_m)
      path_.push_back(pose->pose);
    if (path_due_.due(event.t_s)) publisher_.publish_path(path_);
    if (trial_ && map_due_.due(event.t_s)) {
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
