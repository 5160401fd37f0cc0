#pragma once
// A map drawn as a figure a person can read, as a plotting library would frame it: the map inside axes with
// tick labels in metres, x to the right and y up, the world origin marked, and beside the map (never over it)
// a legend, a colour scale and a scale bar; a title above. A trial's map.png and `vemx-sim map` are drawn
// with it, in C++, so that a report needs no Python.

#include <opencv2/core.hpp>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vemx/robot/types.hpp"

namespace vemx::explorer {

struct LegendItem {
  enum class Mark {
    patch,  ///< a filled box with a thin border: an area's colour
    line,   ///< a short line `thickness` wide
    ring,   ///< an open circle
    dot,    ///< a filled circle
  };
  Mark mark = Mark::patch;
  cv::Scalar colour;
  std::string label;
  int thickness = 2;
};

/// A colour scale drawn as a bar in the legend: `colour(f)` for f in [0, 1] is the colour of from + f * (to - from).
struct ColourScale {
  std::string label;
  double from = 0.0, to = 1.0;
  std::function<cv::Scalar(double)> colour;
};

struct MapFigure {
  cv::Mat map;  ///< BGR, x to the right and y up, px_per_m pixels per metre
  double px_per_m = 40.0;
  robot::Point2 top_left_m;  ///< the world point at the map's top-left corner (its least x and greatest y)
  std::string title;
  std::vector<LegendItem> legend;  ///< the origin's entry is added after these
  std::optional<ColourScale> colour_scale;
  bool grid_lines = false;  ///< faint lines at the ticks across the map, for reading coordinates off it
};

/// Margins around the map, in pixels: tick labels and the y axis's name on the left, the title on top, tick
/// labels and the x axis's name below; on the right the legend panel, kLegendGap from the map.
constexpr int kFigureLeft = 72, kFigureTop = 40, kFigureBottom = 56, kLegendGap = 16, kLegendWidth = 260, kFigureRight = 12;

/// The figure: kFigureLeft + map width + kLegendGap + kLegendWidth + kFigureRight wide (wider where the title
/// needs it at its smallest font), and kFigureTop + kFigureBottom + the greater of the map's height and the
/// legend panel's tall.
cv::Mat draw_map_figure(const MapFigure& figure);

/// Where text of `size` centred on `centre` is drawn (its baseline's left end) so that it lies whole inside
/// an area of `area` pixels, `pad` from each edge: moved in from any edge it would cross.
cv::Point fit_text(cv::Size size, cv::Point centre, cv::Size area, int pad);

/// Text with a white halo under it, readable over any part of a map.
void put_text_with_halo(cv::Mat& image, const std::string& text, cv::Point baseline_left, double scale, const cv::Scalar& colour);

}  // namespace vemx::explorer
