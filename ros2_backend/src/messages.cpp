#include "messages.hpp"

#include <cmath>
#include <initializer_list>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vemx::ros2 {

robot::Pose2 to_pose2(const Eigen::Isometry3d& t) {
  const Eigen::Vector3d x_axis = t.linear() * Eigen::Vector3d::UnitX();
  return {t.translation().x(), t.translation().y(), robot::normalize_angle(std::atan2(x_axis.y(), x_axis.x()))};
}

Eigen::Isometry3d to_isometry(const msg::Transform& t) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translate(Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z));
  out.rotate(Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized());
  return out;
}

Eigen::Isometry3d to_isometry(const msg::Pose& p) { return to_isometry(msg::Transform{{p.position.x, p.position.y, p.position.z}, p.orientation}); }

msg::Quaternion yaw_quaternion(double yaw_rad) { return {0.0, 0.0, std::sin(yaw_rad / 2), std::cos(yaw_rad / 2)}; }

msg::Pose to_pose_msg(const robot::Pose2& p) { return {{p.x_m, p.y_m, 0.0}, yaw_quaternion(p.yaw_rad)}; }

namespace {
/// "(x, y, z)": a vector's components, for a log line.
std::string components(std::initializer_list<double> values) {
  std::string out;
  for (double v : values) out += (out.empty() ? "(" : ", ") + std::to_string(v);
  return out + ")";
}
}  // namespace

std::optional<Rejection> check_quaternion(const msg::Quaternion& q, const std::string& field) {
  if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z) || !std::isfinite(q.w))
    return Rejection{field + ": a component is not finite", components({q.x, q.y, q.z, q.w})};
  const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (std::abs(norm - 1.0) > 1e-3) return Rejection{field + ": not a unit quaternion", "norm " + std::to_string(norm)};
  return std::nullopt;
}

std::optional<Rejection> check_finite(const msg::Vector3& v, const std::string& field) {
  if (std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z)) return std::nullopt;
  return Rejection{field + ": a component is not finite", components({v.x, v.y, v.z})};
}

std::optional<Rejection> check_scan(const msg::LaserScan& scan) {
  if (!std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_max) || !std::isfinite(scan.angle_increment) || scan.angle_increment == 0.0f)
    return Rejection{"angle_increment: the angles must be finite with a non-zero increment",
                     "angle_min " + std::to_string(scan.angle_min) + ", angle_max " + std::to_string(scan.angle_max) + ", angle_increment " +
                         std::to_string(scan.angle_increment)};
  const double beams = std::round(double(scan.angle_max - scan.angle_min) / double(scan.angle_increment)) + 1.0;
  if (beams < 1.0 || beams > 1e6 || double(scan.ranges._length) != beams)
    return Rejection{"ranges: the count disagrees with angle_min, angle_max and angle_increment",
                     std::to_string(scan.ranges._length) + " ranges where they give " + std::to_string(std::llround(beams))};
  if (scan.intensities._length != 0 && scan.intensities._length != scan.ranges._length)
    return Rejection{"intensities: neither none nor one per range",
                     std::to_string(scan.intensities._length) + " intensities for " + std::to_string(scan.ranges._length) + " ranges"};
  if (!(scan.range_max > scan.range_min) || !(scan.range_min >= 0.0f))
    return Rejection{"range_max: must exceed range_min >= 0",
                     "range_min " + std::to_string(scan.range_min) + ", range_max " + std::to_string(scan.range_max)};
  return std::nullopt;
}

std::optional<Rejection> check_map(const msg::OccupancyGrid& map) {
  const msg::MapMetaData& info = map.info;
  if (!(std::isfinite(info.resolution) && info.resolution > 0.0f))
    return Rejection{"info.resolution: not a positive size", std::to_string(info.resolution)};
  if (!std::isfinite(info.origin.position.x) || !std::isfinite(info.origin.position.y))
    return Rejection{"info.origin.position: not finite", std::to_string(info.origin.position.x) + ", " + std::to_string(info.origin.position.y)};
  if (auto bad = check_quaternion(info.origin.orientation, "info.origin.orientation")) return bad;
  if (const double yaw = to_pose2(to_isometry(info.origin)).yaw_rad; std::abs(yaw) > 1e-6)
    return Rejection{"info.origin.orientation: a rotated map is not supported", "yaw " + std::to_string(yaw)};
  if (std::uint64_t(info.width) * info.height != map.data._length || info.width > 100000 || info.height > 100000)
    return Rejection{"data: not width * height cells",
                     std::to_string(map.data._length) + " cells for " + std::to_string(info.width) + " x " + std::to_string(info.height)};
  return std::nullopt;
}

robot::MapGrid to_map(const msg::OccupancyGrid& map, int free_max, int occupied_min, double stamp_s) {
  robot::MapGrid g;
  g.stamp_s = stamp_s;
  g.resolution_m = double(map.info.resolution);
  g.origin = {map.info.origin.position.x, map.info.origin.position.y};
  g.width = int(map.info.width);
  g.height = int(map.info.height);
  g.cells.resize(map.data._length);
  for (std::uint32_t i = 0; i < map.data._length; ++i) {
    const int v = map.data._buffer[i];
    g.cells[i] = std::int8_t(v < 0 || v > 100 ? -1 : v <= free_max ? 0 : v >= occupied_min ? 100 : -1);
  }
  return g;
}

robot::LaserScan to_scan(const msg::LaserScan& scan, double yaw_offset_rad, double stamp_s) {
  robot::LaserScan out;
  out.stamp_s = stamp_s;
  out.angle_min_rad = double(scan.angle_min) + yaw_offset_rad;
  out.angle_increment_rad = double(scan.angle_increment);
  out.range_min_m = scan.range_min;
  out.range_max_m = scan.range_max;
  out.ranges_m.resize(scan.ranges._length);
  for (std::uint32_t i = 0; i < scan.ranges._length; ++i) {
    const float r = scan.ranges._buffer[i];
    out.ranges_m[i] = (std::isnan(r) || r < scan.range_min || r > scan.range_max) ? robot::LaserScan::no_return : r;
  }
  return out;
}

namespace {

int channels_of(const std::string& encoding) {
  if (encoding == "rgb8" || encoding == "bgr8") return 3;
  if (encoding == "mono8") return 1;
  return 0;
}

/// `source` (BGR or grey, any size) as the frame vemx wants.
robot::Image to_frame(const cv::Mat& source, bool source_is_rgb, int width, int height, int channels, double stamp_s) {
  cv::Mat converted;
  if (source.channels() == 1) {
    if (channels == 3)
      cv::cvtColor(source, converted, cv::COLOR_GRAY2RGB);
    else
      converted = source;
  } else {
    if (channels == 1)
      cv::cvtColor(source, converted, source_is_rgb ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
    else if (source_is_rgb)
      converted = source;
    else
      cv::cvtColor(source, converted, cv::COLOR_BGR2RGB);
  }
  cv::Mat sized = converted;
  if (width > 0 && height > 0 && (converted.cols != width || converted.rows != height))
    cv::resize(converted, sized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  robot::Image out;
  out.width = sized.cols;
  out.height = sized.rows;
  out.channels = sized.channels();
  out.stamp_s = stamp_s;
  out.pixels.resize(out.size_bytes());
  const std::size_t row_bytes = std::size_t(out.width) * std::size_t(out.channels);
  for (int r = 0; r < sized.rows; ++r) std::copy_n(sized.ptr<std::uint8_t>(r), row_bytes, out.pixels.data() + std::size_t(r) * row_bytes);
  return out;
}

}  // namespace

std::optional<Rejection> check_image(const msg::Image& image) {
  const std::string encoding = text_of(image.encoding);
  const int channels = channels_of(encoding);
  const std::string size = std::to_string(image.width) + "x" + std::to_string(image.height);
  if (channels == 0) return Rejection{"encoding: not rgb8, bgr8 or mono8", "'" + encoding + "'"};
  if (image.width == 0 || image.height == 0) return Rejection{"width: an empty image", size};
  if (image.width > 16384 || image.height > 16384) return Rejection{"width: larger than 16384 pixels", size};
  if (std::uint64_t(image.step) < std::uint64_t(image.width) * std::uint64_t(channels))
    return Rejection{"step: shorter than a row of pixels",
                     std::to_string(image.step) + " bytes per row for " + std::to_string(image.width) + " " + encoding + " pixels"};
  if (std::uint64_t(image.data._length) != std::uint64_t(image.step) * std::uint64_t(image.height))
    return Rejection{"data: not step x height bytes", std::to_string(image.data._length) + " bytes where step x height is " +
                                                          std::to_string(std::uint64_t(image.step) * image.height)};
  return std::nullopt;
}

robot::Image to_image(const msg::Image& image, int width, int height, int channels, double stamp_s) {
  const std::string encoding = text_of(image.encoding);
  const int source_channels = channels_of(encoding);
  const cv::Mat source(int(image.height), int(image.width), source_channels == 3 ? CV_8UC3 : CV_8UC1, image.data._buffer, std::size_t(image.step));
  return to_frame(source, encoding == "rgb8", width, height, channels, stamp_s);
}

std::optional<robot::Image> to_image(const msg::CompressedImage& image, int width, int height, int channels, double stamp_s) {
  if (image.data._length == 0) return std::nullopt;
  const cv::Mat bytes(1, int(image.data._length), CV_8UC1, image.data._buffer);
  const cv::Mat decoded = cv::imdecode(bytes, channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);  // BGR or grey
  if (decoded.empty()) return std::nullopt;
  return to_frame(decoded, false, width, height, channels, stamp_s);
}

}  // namespace vemx::ros2
