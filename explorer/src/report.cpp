#include "vemx/explorer/report.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "vemx/common/atomic_file.hpp"
#include "vemx/explorer/map_figure.hpp"
#include "vemx/explorer/nav2_map.hpp"

namespace vemx::explorer {

using nlohmann::json;

namespace {

json optional_value(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

/// Looks a field up, naming it (with its path) when it is missing or of the wrong type.
template <typename T>
T field(const json& object, const char* key, const std::string& where) {
  if (!object.is_object() || !object.contains(key)) throw std::runtime_error("report: missing field '" + where + key + "'");
  try {
    return object.at(key).get<T>();
  } catch (const json::exception&) {
    throw std::runtime_error("report: field '" + where + key + "' has the wrong type");
  }
}

std::optional<double> optional_number(const json& object, const char* key, const std::string& where) {
  if (!object.contains(key)) throw std::runtime_error("report: missing field '" + where + key + "'");
  if (object.at(key).is_null()) return std::nullopt;
  return field<double>(object, key, where);
}

}  // namespace

json to_json(const TrialReport& r) {
  const TrialSummary& s = r.summary;
  json rooms = json::array();
  for (const RoomRecord& room : r.rooms) {
    rooms.push_back({{"id", room.id},
                     {"kind", room.kind},
                     {"anomalous", room.anomalous},
                     {"explored", room.explored},
                     {"entered_s", room.entered_s},
                     {"explored_s", optional_value(room.explored_s)},
                     {"time_inside_s", room.time_inside_s},
                     {"ssim_samples", room.ssim_samples},
                     {"ssim_mean", optional_value(room.ssim_mean)},
                     {"ssim_std", optional_value(room.ssim_std)}});
  }
  json swaps = json::array();
  for (const ModelSwapRecord& m : r.model_swaps) swaps.push_back({{"t_s", m.t_s}, {"tick", m.tick}, {"model_id", m.model_id}});
  json forgetting = json::array();
  for (const ForgettingSample& f : r.forgetting)
    forgetting.push_back({{"t_s", f.t_s},
                          {"tick", f.tick},
                          {"after_room", f.after_room ? json(*f.after_room) : json(nullptr)},
                          {"kind", f.kind},
                          {"anomalous", f.anomalous},
                          {"held_out_ssim", f.held_out_ssim}});
  json series = json::array();
  for (const TimeSample& t : r.time_series) {
    series.push_back({{"t_s", t.t_s},
                      {"x", t.x},
                      {"y", t.y},
                      {"yaw", t.yaw},
                      {"coverage_m2", t.coverage_m2},
                      {"room", t.room ? json(*t.room) : json(nullptr)},
                      {"ssim", optional_value(t.ssim)}});
  }
  json robot_topics = json::array();
  for (const auto& t : r.robot.topics) robot_topics.push_back({{"name", t.name}, {"type", t.type}, {"messages", t.messages}, {"rate_hz", t.rate_hz}});
  json robot_details = json::object();
  for (const auto& [key, value] : r.robot.details) robot_details[key] = value;
  const robot::NavigationCounts& n = r.navigation.counts;
  json pauses = json::array();
  for (const NavigationRecord::Pause& p : r.navigation.pauses) pauses.push_back({{"start_s", p.start_s}, {"end_s", p.end_s}});
  return {{"schema_version", r.schema_version},
          {"summary",
           {{"condition", s.condition},
            {"world", s.world},
            {"seed", s.seed},
            {"sim_time_s", s.sim_time_s},
            {"wall_time_s", s.wall_time_s},
            {"path_length_m", s.path_length_m},
            {"coverage_m2", s.coverage_m2},
            {"bumps", s.bumps},
            {"rooms_explored", s.rooms_explored},
            {"anomaly_rooms_explored", s.anomaly_rooms_explored},
            {"end_reason", s.end_reason},
            {"model_id", s.model_id},
            {"clips_skipped", s.clips_skipped},
            {"start_pose", {{"x", s.start_pose.x_m}, {"y", s.start_pose.y_m}, {"yaw", s.start_pose.yaw_rad}}}}},
          {"rooms", rooms},
          {"model_swaps", swaps},
          {"forgetting", forgetting},
          {"settings", r.settings},
          {"robot", {{"kind", r.robot.kind}, {"details", robot_details}, {"topics", robot_topics}, {"rejected", r.robot.rejected}}},
          {"rooms_source", r.rooms_source},
          {"navigation",
           {{"drive", r.navigation.drive},
            {"goals_sent", n.goals_sent},
            {"succeeded", n.succeeded},
            {"aborted", n.aborted},
            {"rejected", n.rejected},
            {"canceled", n.canceled},
            {"cancels_sent", n.cancels_sent},
            {"recoveries", n.recoveries},
            {"first_feedback_s", optional_value(n.first_feedback_s)},
            {"pauses", pauses}}},
          {"time_series", series}};
}

TrialReport report_from_json(const json& j) {
  TrialReport r;
  r.schema_version = field<int>(j, "schema_version", "");
  if (r.schema_version != kReportSchemaVersion)
    throw std::runtime_error("report: schema_version " + std::to_string(r.schema_version) + " is not " + std::to_string(kReportSchemaVersion));
  const json& s = j.at("summary");
  const std::string w = "summary.";
  r.summary.condition = field<std::string>(s, "condition", w);
  r.summary.world = field<std::string>(s, "world", w);
  r.summary.seed = field<std::uint64_t>(s, "seed", w);
  r.summary.sim_time_s = field<double>(s, "sim_time_s", w);
  r.summary.wall_time_s = field<double>(s, "wall_time_s", w);
  r.summary.path_length_m = field<double>(s, "path_length_m", w);
  r.summary.coverage_m2 = field<double>(s, "coverage_m2", w);
  r.summary.bumps = field<std::uint32_t>(s, "bumps", w);
  r.summary.rooms_explored = field<int>(s, "rooms_explored", w);
  r.summary.anomaly_rooms_explored = field<int>(s, "anomaly_rooms_explored", w);
  r.summary.end_reason = field<std::string>(s, "end_reason", w);
  r.summary.model_id = field<std::string>(s, "model_id", w);
  r.summary.clips_skipped = field<int>(s, "clips_skipped", w);
  const json& start = field<json>(s, "start_pose", w);
  r.summary.start_pose = {field<double>(start, "x", w + "start_pose."), field<double>(start, "y", w + "start_pose."),
                          field<double>(start, "yaw", w + "start_pose.")};
  for (const json& room : field<json>(j, "rooms", "")) {
    r.rooms.push_back({field<std::string>(room, "id", "rooms[]."), field<std::string>(room, "kind", "rooms[]."),
                       field<bool>(room, "anomalous", "rooms[]."), field<bool>(room, "explored", "rooms[]."),
                       field<double>(room, "entered_s", "rooms[]."), optional_number(room, "explored_s", "rooms[]."),
                       field<double>(room, "time_inside_s", "rooms[]."), field<int>(room, "ssim_samples", "rooms[]."),
                       optional_number(room, "ssim_mean", "rooms[]."), optional_number(room, "ssim_std", "rooms[].")});
  }
  for (const json& m : field<json>(j, "model_swaps", ""))
    r.model_swaps.push_back(
        {field<double>(m, "t_s", "model_swaps[]."), field<int>(m, "tick", "model_swaps[]."), field<std::string>(m, "model_id", "model_swaps[].")});
  for (const json& f : field<json>(j, "forgetting", "")) {
    const std::string fw = "forgetting[].";
    ForgettingSample sample{field<double>(f, "t_s", fw),       field<int>(f, "tick", fw),       std::nullopt,
                            field<std::string>(f, "kind", fw), field<bool>(f, "anomalous", fw), field<double>(f, "held_out_ssim", fw)};
    if (!f.contains("after_room")) throw std::runtime_error("report: missing field 'forgetting[].after_room'");
    if (!f.at("after_room").is_null()) sample.after_room = field<std::string>(f, "after_room", fw);
    r.forgetting.push_back(std::move(sample));
  }
  const json& robot = field<json>(j, "robot", "");
  r.robot.kind = field<std::string>(robot, "kind", "robot.");
  const json details = field<json>(robot, "details", "robot."), rejected = field<json>(robot, "rejected", "robot.");
  for (const auto& [key, value] : details.items()) {
    if (!value.is_string()) throw std::runtime_error("report: field 'robot.details." + key + "' has the wrong type");
    r.robot.details.emplace_back(key, value.get<std::string>());
  }
  for (const json& t : field<json>(robot, "topics", "robot."))
    r.robot.topics.push_back({field<std::string>(t, "name", "robot.topics[]."), field<std::string>(t, "type", "robot.topics[]."),
                              field<std::uint64_t>(t, "messages", "robot.topics[]."), field<double>(t, "rate_hz", "robot.topics[].")});
  for (const auto& [reason, count] : rejected.items()) {
    if (!count.is_number_unsigned()) throw std::runtime_error("report: field 'robot.rejected' has the wrong type");
    r.robot.rejected[reason] = count.get<std::uint64_t>();
  }
  r.rooms_source = field<std::string>(j, "rooms_source", "");
  const json& navigation = field<json>(j, "navigation", "");
  const std::string nw = "navigation.";
  r.navigation.drive = field<std::string>(navigation, "drive", nw);
  robot::NavigationCounts& n = r.navigation.counts;
  n.goals_sent = field<std::uint64_t>(navigation, "goals_sent", nw);
  n.succeeded = field<std::uint64_t>(navigation, "succeeded", nw);
  n.aborted = field<std::uint64_t>(navigation, "aborted", nw);
  n.rejected = field<std::uint64_t>(navigation, "rejected", nw);
  n.canceled = field<std::uint64_t>(navigation, "canceled", nw);
  n.cancels_sent = field<std::uint64_t>(navigation, "cancels_sent", nw);
  n.recoveries = field<std::uint64_t>(navigation, "recoveries", nw);
  n.first_feedback_s = optional_number(navigation, "first_feedback_s", nw);
  for (const json& p : field<json>(navigation, "pauses", nw))
    r.navigation.pauses.push_back({field<double>(p, "start_s", nw + "pauses[]."), field<double>(p, "end_s", nw + "pauses[].")});
  const json& settings = field<json>(j, "settings", "");
  if (!settings.is_object()) throw std::runtime_error("report: field 'settings' has the wrong type");
  for (const auto& [name, value] : settings.items()) {
    if (!value.is_string()) throw std::runtime_error("report: field 'settings." + name + "' has the wrong type");
    r.settings[name] = value.get<std::string>();
  }
  for (const json& t : field<json>(j, "time_series", "")) {
    const std::string tw = "time_series[].";
    TimeSample sample{field<double>(t, "t_s", tw),   field<double>(t, "x", tw),           field<double>(t, "y", tw),
                      field<double>(t, "yaw", tw),   field<double>(t, "coverage_m2", tw), std::nullopt,
                      optional_number(t, "ssim", tw)};
    if (!t.contains("room")) throw std::runtime_error("report: missing field 'time_series[].room'");
    if (!t.at("room").is_null()) sample.room = field<std::string>(t, "room", tw);
    r.time_series.push_back(sample);
  }
  return r;
}

namespace {

/// The path's colour at fraction `f` of the trial's time: blue at the start to red at the end.
cv::Scalar time_colour(double f) { return {255.0 * (1.0 - f), 0.0, 255.0 * f}; }

std::vector<unsigned char> encode_png(const cv::Mat& image) {
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  return png;
}

const cv::Scalar kFree(255, 255, 255), kOccupied(30, 30, 30), kUnknown(200, 200, 200);
const cv::Scalar kAnomalousRoom(40, 120, 230), kPlainRoom(150, 150, 150), kStart(255, 0, 0), kEnd(0, 0, 255);

}  // namespace

std::vector<unsigned char> render_map_png(const TrialReport& report) {
  const planner::OccupancyGrid& g = report.final_map;
  constexpr int kScale = 2;             // pixels per cell: 2.5 cm per pixel at the default 5 cm grid
  if (g.width <= 0 || g.height <= 0) {  // a trial that ended before its first map (a robot that faulted at once)
    cv::Mat blank(120, 520, CV_8UC3, kFree);
    cv::putText(blank, "no map: the trial ended before its first scan", {16, 66}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
    return encode_png(blank);
  }
  cv::Mat image(g.height * kScale, g.width * kScale, CV_8UC3);
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const std::int8_t v = g.at({x, y});
      const cv::Scalar colour = v == planner::OccupancyGrid::unknown ? kUnknown : v == planner::OccupancyGrid::free ? kFree : kOccupied;
      image(cv::Rect(x * kScale, (g.height - 1 - y) * kScale, kScale, kScale)).setTo(colour);
    }
  }
  const double px_per_m = kScale / g.resolution_m;
  auto to_px = [&](double wx, double wy) {
    return cv::Point(int(std::lround((wx - g.origin.x) * px_per_m)), int(std::lround((g.origin.y + g.height * g.resolution_m - wy) * px_per_m)));
  };
  struct Label {
    std::string text;
    cv::Point centre;
    cv::Scalar colour;
  };
  std::vector<Label> labels;  // drawn over the path, and the start and end over them
  for (const RoomInfo& room : report.room_layout) {
    std::vector<cv::Point> ring;
    double cx = 0, cy = 0;
    for (const auto& p : room.polygon) {
      ring.push_back(to_px(p.x, p.y));
      cx += p.x / double(room.polygon.size());
      cy += p.y / double(room.polygon.size());
    }
    bool explored = false;
    for (const RoomRecord& r : report.rooms) explored |= r.id == room.id && r.explored;
    const cv::Scalar colour = room.anomalous ? kAnomalousRoom : kPlainRoom;
    cv::polylines(image, std::vector<std::vector<cv::Point>>{ring}, true, colour, explored ? 3 : 1, cv::LINE_AA);
    labels.push_back({room.kind + (explored ? " (explored)" : ""), to_px(cx, cy), room.anomalous ? cv::Scalar(20, 90, 200) : cv::Scalar(90, 90, 90)});
  }
  const std::size_t n = report.path.size();
  for (std::size_t i = 1; i < n; ++i) {
    cv::line(image, to_px(report.path[i - 1].x_m, report.path[i - 1].y_m), to_px(report.path[i].x_m, report.path[i].y_m),
             time_colour(double(i) / double(n - 1)), 2, cv::LINE_AA);
  }
  constexpr double kLabelFont = 0.45;
  for (const Label& l : labels) {
    int base = 0;
    const cv::Size size = cv::getTextSize(l.text, cv::FONT_HERSHEY_SIMPLEX, kLabelFont, 1, &base);
    put_text_with_halo(image, l.text, fit_text(size, l.centre, image.size(), 4), kLabelFont, l.colour);
  }
  if (n > 0) {
    cv::circle(image, to_px(report.path.front().x_m, report.path.front().y_m), 6, kStart, 2, cv::LINE_AA);
    cv::circle(image, to_px(report.path.back().x_m, report.path.back().y_m), 5, kEnd, cv::FILLED, cv::LINE_AA);
  }

  const TrialSummary& s = report.summary;
  MapFigure figure;
  figure.map = image;
  figure.px_per_m = px_per_m;
  figure.top_left_m = {g.origin.x, g.origin.y + g.height * g.resolution_m};
  figure.title = s.condition + ", seed " + std::to_string(s.seed) + ", " + s.world + ": " +
                 cv::format("%.0f s, path %.1f m, ", s.sim_time_s, s.path_length_m) + std::to_string(s.rooms_explored) + " of " +
                 std::to_string(report.room_layout.size()) + " rooms explored (" + std::to_string(s.anomaly_rooms_explored) + " anomalous), end " +
                 s.end_reason;
  figure.legend = {{LegendItem::Mark::patch, kFree, "free"},
                   {LegendItem::Mark::patch, kOccupied, "occupied"},
                   {LegendItem::Mark::patch, kUnknown, "unknown"},
                   {LegendItem::Mark::ring, kStart, "start"},
                   {LegendItem::Mark::dot, kEnd, "end"},
                   {LegendItem::Mark::line, kAnomalousRoom, "anomalous room", 1},
                   {LegendItem::Mark::line, kPlainRoom, "plain room", 1},
                   {LegendItem::Mark::line, kPlainRoom, "explored (thick outline)", 3}};
  figure.colour_scale = ColourScale{"path colour: robot time (s)", 0.0, s.sim_time_s, time_colour};
  return encode_png(draw_map_figure(figure));
}

ReportFiles report_files(const TrialReport& report) {
  const bool mapped = report.final_map.width > 0 && report.final_map.height > 0;
  return {to_json(report).dump(2) + "\n", render_map_png(report), mapped ? nav2_pgm(report.final_map) : "",
          mapped ? nav2_yaml(report.final_map, "map.pgm") : ""};
}

void write_report(const TrialReport& report, const std::filesystem::path& dir) {
  const ReportFiles files = report_files(report);
  std::filesystem::create_directories(dir);
  write_file_atomically(dir / "map.png", std::string_view(reinterpret_cast<const char*>(files.png.data()), files.png.size()));
  if (!files.pgm.empty()) {
    write_file_atomically(dir / "map.pgm", files.pgm);
    write_file_atomically(dir / "map.yaml", files.yaml);
  }
  write_file_atomically(dir / "report.json", files.json);  // last: a folder with report.json holds the others
}

}  // namespace vemx::explorer
