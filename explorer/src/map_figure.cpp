#include "vemx/explorer/map_figure.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace vemx::explorer {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickFont = 0.45, kAxisFont = 0.5, kTitleFont = 0.55, kLegendFont = 0.45;
constexpr int kRow = 22;                            // a legend row's height
constexpr int kScaleRows = 64, kScaleBarRows = 44;  // the colour scale's and the scale bar's parts of the panel
const cv::Scalar kBlack(0, 0, 0), kAxisX(0, 0, 220), kAxisY(0, 150, 0);

/// The smallest of 1, 2, 5 times a power of ten that is at least `min_px` pixels long at `px_per_unit`.
double nice_step(double px_per_unit, double min_px) {
  const double raw = min_px / px_per_unit;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * decade >= raw * (1 - 1e-9)) return m * decade;
  return 10 * decade;
}

/// The largest of 1, 2, 5 times a power of ten at most `max_px` pixels long.
double nice_length(double px_per_unit, double max_px) {
  const double raw = max_px / px_per_unit;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * decade <= raw * (1 + 1e-9)) return m * decade;
  return decade;
}

/// A tick's label: as many decimals as the step needs, never "-0".
std::string tick_label(double v, double step) {
  const int decimals = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  if (std::abs(v) < step * 1e-6) v = 0.0;
  return cv::format("%.*f", decimals, v);
}

/// The multiples of `step` in [lo, hi].
std::vector<double> ticks(double lo, double hi, double step) {
  std::vector<double> out;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k += 1) out.push_back(k * step);
  return out;
}

cv::Size text_size(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, 1, &baseline);
}

/// The largest font scale, from `scale` down to 0.35, at which `text` is at most `width` wide.
double fitting_scale(const std::string& text, double scale, int width) {
  while (scale > 0.35 && text_size(text, scale).width > width) scale -= 0.025;
  return scale;
}

void put(cv::Mat& image, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour = kBlack) {
  cv::putText(image, text, at, kFont, scale, colour, 1, cv::LINE_AA);
}

/// The origin's mark: short arrows along +x (red) and +y (green) from a black dot.
void origin_mark(cv::Mat& image, cv::Point at, int length) {
  cv::arrowedLine(image, at, at + cv::Point(length, 0), kAxisX, 2, cv::LINE_AA, 0, 0.3);
  cv::arrowedLine(image, at, at - cv::Point(0, length), kAxisY, 2, cv::LINE_AA, 0, 0.3);
  cv::circle(image, at, 3, kBlack, cv::FILLED, cv::LINE_AA);
}

int legend_height(const MapFigure& f) { return 10 + kRow * int(f.legend.size() + 1) + (f.colour_scale ? kScaleRows : 0) + kScaleBarRows; }

}  // namespace

cv::Point fit_text(cv::Size size, cv::Point centre, cv::Size area, int pad) {
  const int x = std::clamp(centre.x - size.width / 2, pad, std::max(pad, area.width - pad - size.width));
  const int y = std::clamp(centre.y + size.height / 2, pad + size.height, std::max(pad + size.height, area.height - pad));
  return {x, y};
}

void put_text_with_halo(cv::Mat& image, const std::string& text, cv::Point baseline_left, double scale, const cv::Scalar& colour) {
  cv::putText(image, text, baseline_left, kFont, scale, cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
  cv::putText(image, text, baseline_left, kFont, scale, colour, 1, cv::LINE_AA);
}

cv::Mat draw_map_figure(const MapFigure& f) {
  const int w = f.map.cols, h = f.map.rows;
  const int panel_h = legend_height(f);
  // As wide as the map and its legend, or wider where the title needs it at the smallest font.
  const int layout_width = kFigureLeft + w + kLegendGap + kLegendWidth + kFigureRight;
  const double title_scale = fitting_scale(f.title, kTitleFont, layout_width - kFigureLeft - kFigureRight);
  const int width = std::max(layout_width, kFigureLeft + text_size(f.title, title_scale).width + kFigureRight);
  const int height = kFigureTop + std::max(h, panel_h) + kFigureBottom;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect plot(kFigureLeft, kFigureTop, w, h);
  f.map.copyTo(image(plot));

  const double x0 = f.top_left_m.x, y1 = f.top_left_m.y, x1 = x0 + w / f.px_per_m, y0 = y1 - h / f.px_per_m;
  auto px_x = [&](double x) { return kFigureLeft + int(std::lround((x - x0) * f.px_per_m)); };
  auto px_y = [&](double y) { return kFigureTop + int(std::lround((y1 - y) * f.px_per_m)); };
  const double x_step = nice_step(f.px_per_m, 80), y_step = nice_step(f.px_per_m, 48);
  const std::vector<double> xs = ticks(x0, x1, x_step), ys = ticks(y0, y1, y_step);

  if (f.grid_lines) {  // a quarter of the way to mid grey, so that they never read as walls
    cv::Mat lines = image(plot).clone();
    for (double x : xs) cv::line(lines, {px_x(x) - kFigureLeft, 0}, {px_x(x) - kFigureLeft, h - 1}, {110, 110, 110}, 1);
    for (double y : ys) cv::line(lines, {0, px_y(y) - kFigureTop}, {w - 1, px_y(y) - kFigureTop}, {110, 110, 110}, 1);
    cv::addWeighted(image(plot), 0.75, lines, 0.25, 0.0, image(plot));
  }
  const bool origin_inside = x0 <= 0 && 0 <= x1 && y0 <= 0 && 0 <= y1;
  if (origin_inside) origin_mark(image, {px_x(0), px_y(0)}, 28);

  // Axes: the frame, ticks outward with their labels, and each axis's name.
  cv::rectangle(image, {plot.x - 1, plot.y - 1}, {plot.x + w, plot.y + h}, kBlack, 1);
  for (double x : xs) {
    const int px = px_x(x);
    cv::line(image, {px, plot.y + h}, {px, plot.y + h + 5}, kBlack, 1);
    const std::string label = tick_label(x, x_step);
    const cv::Size s = text_size(label, kTickFont);
    put(image, label, {px - s.width / 2, plot.y + h + 8 + s.height}, kTickFont);
  }
  for (double y : ys) {
    const int py = px_y(y);
    cv::line(image, {plot.x - 6, py}, {plot.x - 1, py}, kBlack, 1);
    const std::string label = tick_label(y, y_step);
    const cv::Size s = text_size(label, kTickFont);
    put(image, label, {plot.x - 9 - s.width, py + s.height / 2}, kTickFont);
  }
  const cv::Size xs_name = text_size("x (m)", kAxisFont);
  put(image, "x (m)", {plot.x + w / 2 - xs_name.width / 2, plot.y + h + 46}, kAxisFont);
  {
    const cv::Size s = text_size("y (m)", kAxisFont);
    cv::Mat name(s.height + 8, s.width + 4, CV_8UC3, cv::Scalar(255, 255, 255)), turned;
    put(name, "y (m)", {2, s.height + 2}, kAxisFont);
    cv::rotate(name, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int top = std::clamp(plot.y + h / 2 - turned.rows / 2, 0, height - turned.rows);
    turned.copyTo(image(cv::Rect(4, top, turned.cols, turned.rows)));
  }
  put(image, f.title, {kFigureLeft, 26}, title_scale);

  // The legend panel, to the right of the map.
  const int lx = plot.x + w + kLegendGap, label_x = lx + 44, label_w = kLegendWidth - 44 - 6;
  cv::rectangle(image, {lx, kFigureTop}, {lx + kLegendWidth - 1, kFigureTop + panel_h - 1}, {170, 170, 170}, 1);
  int y = kFigureTop + 10;
  auto row_label = [&](const std::string& text) { put(image, text, {label_x, y + kRow / 2 + 5}, fitting_scale(text, kLegendFont, label_w)); };
  for (const LegendItem& item : f.legend) {
    const int cy = y + kRow / 2, mx = lx + 10;
    switch (item.mark) {
      case LegendItem::Mark::patch:
        cv::rectangle(image, {mx, cy - 6}, {mx + 24, cy + 6}, item.colour, cv::FILLED);
        cv::rectangle(image, {mx, cy - 6}, {mx + 24, cy + 6}, {120, 120, 120}, 1);
        break;
      case LegendItem::Mark::line:
        cv::line(image, {mx, cy}, {mx + 24, cy}, item.colour, item.thickness, cv::LINE_AA);
        break;
      case LegendItem::Mark::ring:
        cv::circle(image, {mx + 12, cy}, 6, item.colour, 2, cv::LINE_AA);
        break;
      case LegendItem::Mark::dot:
        cv::circle(image, {mx + 12, cy}, 6, item.colour, cv::FILLED, cv::LINE_AA);
        break;
    }
    row_label(item.label);
    y += kRow;
  }
  if (origin_inside) origin_mark(image, {lx + 14, y + kRow / 2 + 6}, 16);
  row_label(origin_inside ? "origin (0, 0); +x, +y" : "origin (0, 0): off the map");
  y += kRow;

  if (f.colour_scale) {
    const ColourScale& c = *f.colour_scale;
    put(image, c.label, {lx + 10, y + 17}, fitting_scale(c.label, kLegendFont, kLegendWidth - 20));
    const int bx = lx + 12, bw = kLegendWidth - 24, by = y + 26;
    for (int i = 0; i < bw; ++i) cv::line(image, {bx + i, by}, {bx + i, by + 11}, c.colour(bw > 1 ? double(i) / (bw - 1) : 0.0), 1);
    cv::rectangle(image, {bx - 1, by - 1}, {bx + bw, by + 12}, {120, 120, 120}, 1);
    const double span = c.to - c.from;
    if (span > 0) {
      const double step = nice_step(bw / span, 56);
      for (double v : ticks(c.from, c.to, step)) {
        const int px = bx + int(std::lround((v - c.from) / span * (bw - 1)));
        cv::line(image, {px, by + 12}, {px, by + 16}, kBlack, 1);
        const std::string label = tick_label(v, step);
        const cv::Size s = text_size(label, kTickFont);
        put(image, label, {std::clamp(px - s.width / 2, lx + 2, lx + kLegendWidth - 2 - s.width), by + 20 + s.height}, kTickFont);
      }
    }
    y += kScaleRows;
  }

  // The scale bar: a round length, its ends ticked, its length written above it.
  const double length_m = nice_length(f.px_per_m, kLegendWidth - 40);
  const int bar = int(std::lround(length_m * f.px_per_m)), bx = lx + 12, by = y + 30;
  cv::line(image, {bx, by}, {bx + bar, by}, kBlack, 3);
  cv::line(image, {bx, by - 5}, {bx, by + 5}, kBlack, 1);
  cv::line(image, {bx + bar, by - 5}, {bx + bar, by + 5}, kBlack, 1);
  const std::string label = "scale: " + tick_label(length_m, length_m) + " m";
  put(image, label, {bx, by - 10}, kLegendFont);
  return image;
}

}  // namespace vemx::explorer
