// The maps people look at: a trial's map.png drawn as a figure (axes in metres, origin, legend beside the map,
// room labels inside it), and the grid as Nav2's map_saver writes it (map.pgm + map.yaml), exact to the byte.

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "vemx/explorer/map_figure.hpp"
#include "vemx/explorer/nav2_map.hpp"
#include "vemx/explorer/report.hpp"

using namespace vemx;
using planner::OccupancyGrid;

namespace {

/// A 10 x 8 m map (200 x 160 cells of 5 cm) whose lower-left corner is at (-2, -3): free, with a wall along
/// its top, unknown on its right quarter, and a room in its right-hand corner whose label would run off.
explorer::TrialReport map_report() {
  explorer::TrialReport r;
  r.summary = {"frontier", "eight_rooms", 7, 240.0, 3.0, 20.5, 55.0, 0, 1, 1, "time_limit", {0.5, 0.5, 0.0}, ""};
  r.final_map = OccupancyGrid(0.05, {-2.0, -3.0}, 200, 160, OccupancyGrid::free);
  for (int x = 0; x < 200; ++x) r.final_map.at({x, 159}) = OccupancyGrid::occupied;
  for (int y = 0; y < 159; ++y)
    for (int x = 150; x < 200; ++x) r.final_map.at({x, y}) = OccupancyGrid::unknown;
  r.room_layout = {{"east", "dynamic_objects", true, {{6.0, -3.0}, {8.0, -3.0}, {8.0, -1.0}, {6.0, -1.0}}}};
  r.rooms.push_back({"east", "dynamic_objects", true, true, 100.0, 110.0, 20.0, 0, std::nullopt, std::nullopt});
  for (int i = 0; i <= 100; ++i) r.path.push_back({0.5 + 0.05 * i, 0.5, 0.0});
  return r;
}

cv::Mat decode(const std::vector<unsigned char>& png) { return cv::imdecode(png, cv::IMREAD_COLOR); }

bool dark(const cv::Vec3b& p) { return p[0] < 128 && p[1] < 128 && p[2] < 128; }

/// Whether any pixel of `area` of `image` is dark.
bool any_dark(const cv::Mat& image, cv::Rect area) {
  for (int y = area.y; y < area.y + area.height; ++y)
    for (int x = area.x; x < area.x + area.width; ++x)
      if (dark(image.at<cv::Vec3b>(y, x))) return true;
  return false;
}

std::string read(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(MapFigure, TheTrialMapIsAFigureWithAxesAndALegendBesideTheMap) {
  const cv::Mat image = decode(explorer::render_map_png(map_report()));
  // 400 x 320 pixels of map (2 per cell) inside margins: 72 left, 40 top, 56 below, and right of it a 16-pixel
  // gap, the 260-pixel legend panel and 12 pixels. The legend (8 entries and the origin, the time scale, the
  // scale bar) is 316 tall, less than the map.
  ASSERT_EQ(image.cols, 72 + 400 + 16 + 260 + 12);
  ASSERT_EQ(image.rows, 40 + 320 + 56);
  // The frame around the map, one pixel outside it.
  EXPECT_TRUE(dark(image.at<cv::Vec3b>(40 + 160, 71)));
  EXPECT_TRUE(dark(image.at<cv::Vec3b>(40 + 320, 72 + 200)));
  // Tick labels below the x axis at x = 0 (80 pixels from the left edge, -2 m) and left of the y axis at
  // y = 0 (its row 3 m above the bottom).
  EXPECT_TRUE(any_dark(image, {72 + 80 - 6, 40 + 320 + 8, 12, 14}));
  EXPECT_TRUE(any_dark(image, {72 - 20, 40 + 320 - 120 - 7, 12, 14}));
  // Nothing is drawn in the gap between the map and the legend: the legend is not over the data.
  EXPECT_FALSE(any_dark(image, {72 + 400 + 2, 40, 12, 320}));
  // The origin is marked where it lies: its +x arrow is red, 3 m above the bottom and 2 m from the left edge.
  const cv::Vec3b arrow = image.at<cv::Vec3b>(40 + 320 - 120, 72 + 80 + 10);
  EXPECT_GT(arrow[2], 150);
  EXPECT_LT(arrow[1], 100);
}

TEST(MapFigure, ARoomLabelNearTheEdgeIsMovedInsideTheMap) {
  // "dynamic_objects (explored)" centred on a room in the map's lower right corner ran off it ("dyn").
  const cv::Size text(180, 10), area(400, 320);
  EXPECT_EQ(explorer::fit_text(text, {360, 300}, area, 4), cv::Point(400 - 4 - 180, 300 + 5));
  EXPECT_EQ(explorer::fit_text(text, {20, 2}, area, 4), cv::Point(4, 4 + 10));
  EXPECT_EQ(explorer::fit_text(text, {200, 318}, area, 4), cv::Point(110, 320 - 4));
  EXPECT_EQ(explorer::fit_text(text, {200, 100}, area, 4), cv::Point(110, 105));
  // Drawn: the label of the room at the map's right-hand edge has every pixel that the same label has on a room
  // in the middle of the map, and its last one 4 pixels inside the map.
  auto label_pixels = [](const explorer::TrialReport& report, int* rightmost) {
    const cv::Mat image = decode(explorer::render_map_png(report));
    int count = 0;
    for (int y = 40 + 260; y < 40 + 320; ++y)
      for (int x = 72; x < 72 + 400; ++x) {
        const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
        if (p[0] < 60 && p[1] < 110 && p[2] > 150) {  // the anomalous room's label, darker than its outline
          ++count;
          *rightmost = std::max(*rightmost, x);
        }
      }
    return count;
  };
  explorer::TrialReport middle = map_report();
  middle.room_layout[0].polygon = {{2.0, -3.0}, {4.0, -3.0}, {4.0, -1.0}, {2.0, -1.0}};
  int rightmost = -1, unused = -1;
  const int at_edge = label_pixels(map_report(), &rightmost);
  EXPECT_GT(at_edge, 60);
  EXPECT_EQ(at_edge, label_pixels(middle, &unused));
  EXPECT_GT(rightmost, 72 + 380);
  EXPECT_LE(rightmost, 72 + 400 - 4);
}

TEST(MapFigure, AFigureIsWideEnoughForItsTitle) {
  // A 2 x 1.5 m map (a trial cut short) is narrower than its title at the smallest font: the figure widens.
  explorer::TrialReport r = map_report();
  r.final_map = OccupancyGrid(0.05, {-1.0, -1.0}, 40, 30, OccupancyGrid::free);
  r.room_layout.clear();
  r.path = {{0.5, -0.5, 0.0}, {0.6, -0.2, 0.0}};
  const cv::Mat image = decode(explorer::render_map_png(r));
  ASSERT_GT(image.cols, 72 + 80 + 16 + 260 + 12);
  int rightmost = -1;
  for (int y = 8; y < 32; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (dark(image.at<cv::Vec3b>(y, x))) rightmost = std::max(rightmost, x);
  EXPECT_GT(rightmost, image.cols - 12 - 6);
  EXPECT_LT(rightmost, image.cols - 12 + 2);
}

TEST(MapFigure, AWorldMapHasItsCoordinates) {
  explorer::MapFigure f;
  f.map = cv::Mat(400, 500, CV_8UC3, cv::Scalar(255, 255, 255));
  f.px_per_m = 40;
  f.top_left_m = {-6.25, 5.0};
  f.legend = {{explorer::LegendItem::Mark::line, {40, 40, 40}, "wall", 3}};
  f.grid_lines = true;
  const cv::Mat image = explorer::draw_map_figure(f);
  // No colour scale: the legend is 10 + 2 rows of 22 + the scale bar's 44 pixels, less than the map.
  EXPECT_EQ(image.cols, 72 + 500 + 16 + 260 + 12);
  EXPECT_EQ(image.rows, 40 + 400 + 56);
  // A faint grid line at x = 0 m (250 pixels in), lighter than a wall.
  const cv::Vec3b line = image.at<cv::Vec3b>(40 + 10, 72 + 250);
  EXPECT_LT(line[0], 255);
  EXPECT_GT(line[0], 180);
}

TEST(Nav2Map, ThePgmIsMapSaversTrinaryImageTopRowFirst) {
  OccupancyGrid g(0.05, {-1.25, 2.5}, 4, 3, OccupancyGrid::unknown);
  g.at({0, 0}) = OccupancyGrid::occupied;  // lower left: the last row's first byte
  g.at({3, 0}) = OccupancyGrid::free;
  g.at({1, 2}) = OccupancyGrid::free;  // top row
  g.at({2, 1}) = 50;                   // between the thresholds: unknown, as map_saver writes it
  const std::string header = "P5\n# CREATOR: vemx 0.05 m/pix\n4 3\n255\n";
  const std::string cells = {char(205), char(254), char(205), char(205),  //
                             char(205), char(205), char(205), char(205),  //
                             char(0),   char(205), char(205), char(254)};
  EXPECT_EQ(explorer::nav2_pgm(g), header + cells);
}

TEST(Nav2Map, TheYamlHasMapSaversFieldsAndTheGridsOriginExactly) {
  const OccupancyGrid g(0.05, {-12.55, 3.1}, 4, 3);
  EXPECT_EQ(explorer::nav2_yaml(g, "map.pgm"),
            "image: map.pgm\nmode: trinary\nresolution: 0.05\norigin: [-12.55, 3.1, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  // An image name YAML would misread is quoted.
  EXPECT_EQ(explorer::nav2_yaml(g, "my map: 1.pgm").substr(0, 23), "image: \"my map: 1.pgm\"\n");
}

TEST(Nav2Map, UnderTheYamlsThresholdsNav2ReadsEveryCellBackAsItWas) {
  // nav2_map_server's trinary rule: occupancy (255 - v) / 255; above occupied_thresh occupied, below
  // free_thresh free, else unknown. Map_saver's own default free_thresh 0.25 would read unknown 205 as free.
  auto read_back = [](unsigned char v, double free_thresh) {
    const double occ = (255.0 - v) / 255.0;
    return explorer::kNav2OccupiedThresh < occ ? 100 : occ < free_thresh ? 0 : -1;
  };
  EXPECT_EQ(read_back(explorer::kPgmOccupied, explorer::kNav2FreeThresh), 100);
  EXPECT_EQ(read_back(explorer::kPgmFree, explorer::kNav2FreeThresh), 0);
  EXPECT_EQ(read_back(explorer::kPgmUnknown, explorer::kNav2FreeThresh), -1);
  EXPECT_EQ(read_back(explorer::kPgmUnknown, 0.25), 0);
}

TEST(Nav2Map, AReportFolderHasMapPgmAndYamlBesideMapPng) {
  const auto dir = std::filesystem::temp_directory_path() / "vemx_map_figure_test";
  std::filesystem::remove_all(dir);
  const explorer::TrialReport report = map_report();
  explorer::write_report(report, dir);
  EXPECT_EQ(read(dir / "map.pgm"), explorer::nav2_pgm(report.final_map));
  EXPECT_EQ(read(dir / "map.yaml"),
            "image: map.pgm\nmode: trinary\nresolution: 0.05\norigin: [-2, -3, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "map.pgm.tmp"));
  // A trial that ended before its first map has a map.png saying so, and no grid to write.
  std::filesystem::remove_all(dir);
  explorer::TrialReport empty = report;
  empty.final_map = OccupancyGrid();
  explorer::write_report(empty, dir);
  EXPECT_TRUE(std::filesystem::exists(dir / "map.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "map.pgm"));
  EXPECT_FALSE(std::filesystem::exists(dir / "map.yaml"));
  std::filesystem::remove_all(dir);
}
