#include "drawing.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

namespace vemx::sim::tools {

namespace {

cv::Scalar bgr(const std::array<float, 3>& rgb) { return {rgb[2] * 255.0, rgb[1] * 255.0, rgb[0] * 255.0}; }

cv::Scalar room_tint(AnomalyKind kind) {
  switch (kind) {
    case AnomalyKind::none:
      return {235, 235, 235};
    case AnomalyKind::vegetation:
      return {190, 235, 190};
    case AnomalyKind::static_objects:
      return {180, 215, 245};
    case AnomalyKind::dynamic_people:
      return {225, 190, 240};
    case AnomalyKind::dynamic_objects:
      return {245, 210, 180};
    case AnomalyKind::multi_dynamic:
      return {200, 180, 245};
    case AnomalyKind::noisy_tv:
      return {170, 170, 170};
  }
  return {235, 235, 235};
}

std::vector<cv::Point> footprint(const MapCanvas& canvas, const Part& part, Vec2 origin, double yaw) {
  std::vector<cv::Point> corners;
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto place = [&](double lx, double ly) {
    const double wx = part.center.x + lx, wy = part.center.y + ly;
    return canvas.to_px({origin.x + c * wx - s * wy, origin.y + s * wx + c * wy});
  };
  if (part.shape == ShapeKind::cylinder) {
    for (int i = 0; i < 16; ++i) {
      const double a = i * 2 * M_PI / 16;
      corners.push_back(place(part.size_m[0] / 2 * std::cos(a), part.size_m[0] / 2 * std::sin(a)));
    }
  } else {
    const double pc = std::cos(part.yaw_rad), ps = std::sin(part.yaw_rad);
    for (auto [sx, sy] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}) {
      const double lx = sx * part.size_m[0] / 2, ly = sy * part.size_m[1] / 2;
      corners.push_back(place(pc * lx - ps * ly, ps * lx + pc * ly));
    }
  }
  return corners;
}

}  // namespace

cv::Point MapCanvas::to_px(Vec2 p) const {
  return {int(std::lround((p.x - bounds.min.x) * px_per_m)), int(std::lround((bounds.max.y - p.y) * px_per_m))};
}

MapCanvas draw_world_map(const World& world, double px_per_m) {
  MapCanvas canvas;
  canvas.px_per_m = px_per_m;
  const double margin = 0.5;
  canvas.bounds = {{world.bounds.min.x - margin, world.bounds.min.y - margin}, {world.bounds.max.x + margin, world.bounds.max.y + margin}};
  const int w = int(std::ceil((canvas.bounds.max.x - canvas.bounds.min.x) * px_per_m));
  const int h = int(std::ceil((canvas.bounds.max.y - canvas.bounds.min.y) * px_per_m));
  canvas.image = cv::Mat(h, w, CV_8UC3, cv::Scalar(255, 255, 255));

  for (const Room& room : world.rooms) {
    std::vector<cv::Point> ring;
    for (const Vec2& v : room.polygon) ring.push_back(canvas.to_px(v));
    cv::fillPoly(canvas.image, std::vector<std::vector<cv::Point>>{ring}, room_tint(room.kind));
  }
  std::vector<cv::Point> spawn;
  for (const Vec2& v : world.spawn_polygon) spawn.push_back(canvas.to_px(v));
  cv::polylines(canvas.image, std::vector<std::vector<cv::Point>>{spawn}, true, {200, 160, 120}, 1, cv::LINE_AA);

  for (const Wall& wall : world.walls) {
    cv::line(canvas.image, canvas.to_px(wall.from), canvas.to_px(wall.to), {40, 40, 40}, std::max(2, int(std::lround(wall.thickness_m * px_per_m))),
             cv::LINE_AA);
  }
  for (const StaticObject& object : world.objects) {
    for (const Part& part : object.parts)
      cv::fillPoly(canvas.image, std::vector<std::vector<cv::Point>>{footprint(canvas, part, {0, 0}, 0)},
                   bgr(world.surfaces[std::size_t(part.surface)].color) * 0.8, cv::LINE_AA);
  }
  for (const Actor& actor : world.actors) {
    std::vector<cv::Point> path;
    for (const Vec2& v : actor.path) path.push_back(canvas.to_px(v));
    if (path.size() > 1) cv::polylines(canvas.image, path, actor.loop, {60, 60, 200}, 1, cv::LINE_AA);
    for (const Part& part : actor.parts)
      cv::fillPoly(canvas.image, std::vector<std::vector<cv::Point>>{footprint(canvas, part, actor.path.front(), 0)},
                   bgr(world.surfaces[std::size_t(part.surface)].color), cv::LINE_AA);
  }
  for (const Room& room : world.rooms) {
    cv::line(canvas.image, canvas.to_px(room.doorway_from), canvas.to_px(room.doorway_to), {0, 160, 255}, 2, cv::LINE_AA);
    Vec2 c{0, 0};
    for (const Vec2& v : room.polygon) c = {c.x + v.x / double(room.polygon.size()), c.y + v.y / double(room.polygon.size())};
    const std::string label = room.id + ": " + std::string(to_string(room.kind));
    const double font = 0.0095 * px_per_m;
    int baseline = 0;
    const cv::Size size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, font, 1, &baseline);
    const cv::Point at = canvas.to_px(c) - cv::Point(size.width / 2, -size.height / 2);
    cv::putText(canvas.image, label, at, cv::FONT_HERSHEY_SIMPLEX, font, {0, 0, 0}, 1, cv::LINE_AA);
  }
  return canvas;
}

void draw_path(MapCanvas& canvas, const std::vector<robot::Pose2>& path) {
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double t = double(i) / double(path.size());
    cv::line(canvas.image, canvas.to_px({path[i - 1].x_m, path[i - 1].y_m}), canvas.to_px({path[i].x_m, path[i].y_m}),
             {255.0 * (1 - t), 0, 255.0 * t}, 2, cv::LINE_AA);
  }
  if (path.empty()) return;
  cv::circle(canvas.image, canvas.to_px({path.front().x_m, path.front().y_m}), 6, {255, 0, 0}, 2, cv::LINE_AA);
  const robot::Pose2& end = path.back();
  cv::circle(canvas.image, canvas.to_px({end.x_m, end.y_m}), 6, {0, 0, 255}, cv::FILLED, cv::LINE_AA);
  cv::line(canvas.image, canvas.to_px({end.x_m, end.y_m}),
           canvas.to_px({end.x_m + 0.4 * std::cos(end.yaw_rad), end.y_m + 0.4 * std::sin(end.yaw_rad)}), {0, 0, 255}, 2, cv::LINE_AA);
}

cv::Mat to_mat(const robot::Image& image) {
  cv::Mat mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat out;
  if (image.channels == 3) {
    cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  } else {
    out = mat.clone();
  }
  return out;
}

cv::Mat frame_strip(const std::vector<robot::Image>& frames, int columns, int min_tile_px) {
  if (frames.empty()) return {};
  const int scale = std::max(1, (min_tile_px + frames[0].width - 1) / frames[0].width);
  const int tw = frames[0].width * scale, th = frames[0].height * scale, gap = 2;
  const int cols = std::min<int>(columns, int(frames.size()));
  const int rows = (int(frames.size()) + cols - 1) / cols;
  cv::Mat strip(rows * (th + gap) - gap, cols * (tw + gap) - gap, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    cv::Mat tile = to_mat(frames[i]), big;
    if (tile.channels() == 1) cv::cvtColor(tile, tile, cv::COLOR_GRAY2BGR);
    cv::resize(tile, big, {tw, th}, 0, 0, cv::INTER_NEAREST);
    const int r = int(i) / cols, c = int(i) % cols;
    big.copyTo(strip(cv::Rect(c * (tw + gap), r * (th + gap), tw, th)));
  }
  return strip;
}

}  // namespace vemx::sim::tools
