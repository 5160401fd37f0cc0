#pragma once
// Pictures for people: the world from above, a driven path, camera frames as PNG-ready matrices.

#include <opencv2/core.hpp>
#include <vector>

#include "vemx/robot/types.hpp"
#include "vemx/sim_backend/world.hpp"

namespace vemx::sim::tools {

struct MapCanvas {
  cv::Mat image;  ///< BGR
  double px_per_m = 40.0;
  Bounds bounds;
  cv::Point to_px(Vec2 p) const;
};

/// Walls, objects, actor paths, the spawn region, and each room shaded by kind and labelled "id: kind".
MapCanvas draw_world_map(const World& world, double px_per_m = 40.0);
/// The path as a line coloured from blue (start) to red (end), with start and end marked.
void draw_path(MapCanvas& canvas, const std::vector<robot::Pose2>& path);
/// A camera frame as an OpenCV matrix (grey stays grey, RGB becomes BGR).
cv::Mat to_mat(const robot::Image& image);
/// Frames side by side, `columns` per row, each scaled up (nearest) to at least `min_tile_px`.
cv::Mat frame_strip(const std::vector<robot::Image>& frames, int columns, int min_tile_px = 96);

}  // namespace vemx::sim::tools
