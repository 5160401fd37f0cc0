// The experiment's files: the summary as Markdown and JSON, and the paper's figures 5-8 as PNGs (OpenCV).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "vemx/common/atomic_file.hpp"
#include "vemx/experiment/experiment.hpp"
#include "vemx/proto/frame.hpp"

namespace vemx::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const cv::Scalar kBlue{180, 110, 30}, kOrange{30, 140, 240}, kBlack{0, 0, 0}, kGrey{200, 200, 200};

void text(cv::Mat& m, const std::string& s, cv::Point at, double scale = 0.45, cv::Scalar colour = kBlack) {
  cv::putText(m, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

std::string p_text(const json& p) {
  if (p.is_null()) return "-";
  const double v = p.get<double>();
  if (v < 0.001) {
    std::ostringstream s;
    s.precision(2);
    s << std::scientific << v;
    return s.str();
  }
  return fixed(v, 3);
}

void write_text(const fs::path& path, const std::string& data) { write_file_atomically(path, data); }

void write_png(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write " + path.string());
}

/// Figure 5: anomaly and plain rooms explored per condition, side by side.
cv::Mat rooms_figure(const json& summary) {
  const auto& conditions = summary.at("conditions");
  const int w = 160 * int(conditions.size()) + 120, h = 380, left = 60, bottom = 60, top = 40;
  cv::Mat m(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  int highest = 1;
  for (const auto& c : conditions) highest = std::max({highest, c.at("anomaly_rooms").get<int>(), c.at("plain_rooms").get<int>()});
  auto y_of = [&](double v) { return int(h - bottom - v / highest * (h - bottom - top)); };
  cv::line(m, {left, h - bottom}, {w - 20, h - bottom}, kBlack);
  cv::line(m, {left, top}, {left, h - bottom}, kBlack);
  for (int v = 0; v <= highest; v += std::max(1, highest / 5)) {
    cv::line(m, {left - 4, y_of(v)}, {left, y_of(v)}, kBlack);
    text(m, std::to_string(v), {left - 30, y_of(v) + 5});
  }
  int x = left + 30;
  for (const auto& c : conditions) {
    const int a = c.at("anomaly_rooms").get<int>(), p = c.at("plain_rooms").get<int>();
    cv::rectangle(m, {x, y_of(a)}, {x + 50, h - bottom}, kBlue, cv::FILLED);
    cv::rectangle(m, {x + 55, y_of(p)}, {x + 105, h - bottom}, kOrange, cv::FILLED);
    text(m, std::to_string(a), {x + 18, y_of(a) - 6});
    text(m, std::to_string(p), {x + 73, y_of(p) - 6});
    text(m, c.at("condition").get<std::string>(), {x, h - bottom + 22});
    x += 160;
  }
  cv::rectangle(m, {w - 150, 12}, {w - 138, 24}, kBlue, cv::FILLED);
  text(m, "anomaly rooms", {w - 132, 23});
  cv::rectangle(m, {w - 150, 30}, {w - 138, 42}, kOrange, cv::FILLED);
  text(m, "plain rooms", {w - 132, 41});
  text(m, "Rooms explored, summed over the trials", {left, 22}, 0.55);
  return m;
}

struct Pooled {
  long n = 0;
  double sum = 0, sum_sq_within = 0;
  std::vector<std::pair<long, double>> parts;  // (n, mean) for the between-room part
};

/// The results of the condition the SSIM figures show: lstm-inference if it ran, else the first with SSIM.
const TrialResult* ssim_source(const std::vector<TrialResult>& results, bool with_map) {
  for (const char* preferred : {"lstm-inference", "lstm-learning", "vae"})
    for (const auto& r : results)
      if (r.condition == preferred && (!with_map || r.map)) return &r;
  return nullptr;
}

cv::Scalar ssim_colour(double ssim, double lo, double hi) {
  const double t = std::clamp((ssim - lo) / std::max(1e-9, hi - lo), 0.0, 1.0);  // 0 red (low) .. 1 blue (high)
  return cv::Scalar(255 * t, 40, 255 * (1 - t));
}

}  // namespace

std::vector<fs::path> write_outputs(const ExperimentPlan& plan, const std::vector<TrialResult>& results, const json& summary) {
  std::vector<fs::path> written;
  fs::create_directories(plan.out);
  write_text(plan.out / "summary.json", summary.dump(2) + "\n");
  written.push_back(plan.out / "summary.json");

  std::ostringstream md;
  md << "# vemx experiment: " << plan.world << ", " << plan.minutes << " min per trial, seeds";
  for (auto s : plan.seeds) md << " " << s;
  md << "\n\n| condition | trials | anomaly rooms | plain rooms | anomalous share | first room anomalous | p vs frontier | p vs lstm-inference | wall time |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : summary.at("conditions")) {
    md << "| " << c.at("condition").get<std::string>() << " | " << c.at("trials") << " | " << c.at("anomaly_rooms") << " | " << c.at("plain_rooms")
       << " | " << (c.at("anomaly_share").is_null() ? "-" : fixed(100 * c.at("anomaly_share").get<double>(), 0) + "%") << " | "
       << c.at("first_room_anomalous") << " of " << c.at("trials_with_a_room") << " | " << p_text(c.at("p_vs_frontier")) << " | "
       << p_text(c.at("p_vs_lstm_inference")) << " | " << fixed(c.at("wall_time_s").get<double>(), 0) << " s |\n";
  }
  md << "\np: Fisher's exact test (two-sided) of anomaly vs plain rooms explored, against the named condition.\n";
  std::set<std::string> kinds;
  for (const auto& c : summary.at("conditions"))
    for (const auto& [kind, seconds] : c.at("time_in_rooms_by_kind_s").items()) kinds.insert(kind);
  md << "\n| condition | mean coverage |";
  for (const auto& kind : kinds) md << " time in " << kind << " rooms |";
  md << "\n| --- | --- |";
  for (std::size_t i = 0; i < kinds.size(); ++i) md << " --- |";
  md << "\n";
  for (const auto& c : summary.at("conditions")) {
    md << "| " << c.at("condition").get<std::string>() << " | "
       << (c.at("coverage_m2_mean").is_null() ? "-" : fixed(c.at("coverage_m2_mean").get<double>(), 1) + " m²") << " |";
    for (const auto& kind : kinds) {
      const json& t = c.at("time_in_rooms_by_kind_s");
      md << " " << (t.contains(kind) ? fixed(t.at(kind).get<double>(), 0) + " s" : std::string("0 s")) << " |";
    }
    md << "\n";
  }
  md << "\nTimes are means per trial of the robot time spent inside rooms of each kind.\n";
  bool any_forgetting = false;
  for (const auto& c : summary.at("conditions")) any_forgetting |= !c.at("forgetting").is_null();
  if (any_forgetting) {
    auto ssim_text = [](const json& v) { return v.is_null() ? std::string("-") : fixed(v.get<double>(), 3); };
    md << "\n| condition | held-out SSIM at the start | after an anomalous room | after a plain room |\n| --- | --- | --- | --- |\n";
    for (const auto& c : summary.at("conditions")) {
      const json& f = c.at("forgetting");
      if (f.is_null()) continue;
      md << "| " << c.at("condition").get<std::string>() << " | " << ssim_text(f.at("held_out_ssim_start")) << " | "
         << ssim_text(f.at("held_out_ssim_after_anomalous_room")) << " (" << f.at("rooms_left_anomalous") << " rooms left) | "
         << ssim_text(f.at("held_out_ssim_after_plain_room")) << " (" << f.at("rooms_left_plain") << " rooms left) |\n";
    }
    md << "\nForgetting: the learner's mean SSIM on held-out empty-world clips, at the start and each time the robot left a room.\n";
  }
  md << "\n## Checkpoints\n\n| condition | sha256 at the start of its trials |\n| --- | --- |\n";
  for (const auto& c : summary.at("conditions")) {
    std::string ids;
    for (const auto& id : c.at("model_ids")) ids += (ids.empty() ? "`" : ", `") + id.get<std::string>() + "`";
    md << "| " << c.at("condition").get<std::string>() << " | " << (ids.empty() ? "none" : ids) << " |\n";
  }
  md << "\n## Settings\n\nOverridden by this experiment (`--set`):";
  if (plan.options.empty()) md << " none";
  for (const auto& [k, v] : plan.options) md << " `" << k << "=" << v << "`";
  md << ".\n\nEvery effective trial setting (as the reports record them):\n\n| setting | value |\n| --- | --- |\n";
  for (const auto& [name, value] : summary.at("settings").items()) md << "| `" << name << "` | " << value.get<std::string>() << " |\n";
  for (const auto& [name, values] : summary.at("settings_differing").items()) {
    std::string list;
    for (const auto& v : values) list += (list.empty() ? "" : " / ") + v.get<std::string>();
    md << "| `" << name << "` | differed between trials: " << list << " |\n";
  }
  write_text(plan.out / "summary.md", md.str());
  written.push_back(plan.out / "summary.md");
  write_png(plan.out / "rooms.png", rooms_figure(summary));
  written.push_back(plan.out / "rooms.png");

  // Figure 8: SSIM per room kind, pooled over the rooms of every trial of the SSIM condition.
  const TrialResult* source = ssim_source(results, false);
  if (source) {
    std::map<std::string, Pooled> kinds;
    for (const auto& r : results) {
      if (r.condition != source->condition) continue;
      for (const json& room : r.report.at("rooms")) {
        const long n = room.value("ssim_samples", 0);
        if (n == 0 || room.at("ssim_mean").is_null()) continue;
        Pooled& k = kinds[room.at("kind").get<std::string>()];
        const double mean = room.at("ssim_mean").get<double>(), sd = room.at("ssim_std").is_null() ? 0.0 : room.at("ssim_std").get<double>();
        k.n += n;
        k.sum += n * mean;
        k.sum_sq_within += (n - 1) * sd * sd;
        k.parts.push_back({n, mean});
      }
    }
    std::ostringstream csv;
    csv << "condition,kind,samples,mean,std\n";
    struct Row {
      std::string kind;
      double mean, sd;
      long n;
    };
    std::vector<Row> rows;
    for (const auto& [kind, k] : kinds) {
      const double mean = k.sum / double(k.n);
      double between = 0;
      for (const auto& [n, m] : k.parts) between += n * (m - mean) * (m - mean);
      const double sd = k.n > 1 ? std::sqrt((k.sum_sq_within + between) / double(k.n - 1)) : 0.0;
      rows.push_back({kind, mean, sd, k.n});
      csv << source->condition << "," << kind << "," << k.n << "," << mean << "," << sd << "\n";
    }
    write_text(plan.out / "ssim_by_kind.csv", csv.str());
    written.push_back(plan.out / "ssim_by_kind.csv");
    const int w = 130 * std::max<int>(1, int(rows.size())) + 100, h = 360, left = 60, bottom = 60, top = 40;
    cv::Mat m(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
    const double lo = 0.5, hi = 1.0;
    auto y_of = [&](double v) { return int(h - bottom - std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * (h - bottom - top)); };
    cv::line(m, {left, h - bottom}, {w - 20, h - bottom}, kBlack);
    cv::line(m, {left, top}, {left, h - bottom}, kBlack);
    for (double v = lo; v <= hi + 1e-9; v += 0.1) text(m, fixed(v, 1), {left - 35, y_of(v) + 5});
    int x = left + 30;
    for (const Row& r : rows) {
      cv::rectangle(m, {x, y_of(r.mean)}, {x + 60, h - bottom}, r.kind == "none" ? kOrange : kBlue, cv::FILLED);
      cv::line(m, {x + 30, y_of(r.mean - r.sd)}, {x + 30, y_of(r.mean + r.sd)}, kBlack, 2);
      text(m, fixed(r.mean, 3), {x + 5, y_of(r.mean + r.sd) - 6});
      text(m, r.kind, {x - 10, h - bottom + 20}, 0.4);
      text(m, "n=" + std::to_string(r.n), {x + 5, h - bottom + 38}, 0.4);
      x += 130;
    }
    text(m, "SSIM per room kind (" + source->condition + "), mean and standard deviation", {left, 22}, 0.5);
    write_png(plan.out / "ssim_by_kind.png", m);
    written.push_back(plan.out / "ssim_by_kind.png");

    // Figure 7: one trial's SSIM over time, the rooms it was in as bands.
    const json& series = source->report.at("time_series");
    std::map<std::string, bool> anomalous;
    std::map<std::string, std::string> kind_of;
    for (const json& room : source->report.at("rooms")) {
      anomalous[room.at("id").get<std::string>()] = room.at("anomalous").get<bool>();
      kind_of[room.at("id").get<std::string>()] = room.at("kind").get<std::string>();
    }
    const double duration = std::max(1.0, source->report.at("summary").at("sim_time_s").get<double>());
    const int tw = 900, th = 320, tl = 60, tb = 50, tt = 40;
    cv::Mat trace(th, tw, CV_8UC3, cv::Scalar(255, 255, 255));
    auto tx = [&](double t) { return int(tl + t / duration * (tw - tl - 20)); };
    auto ty = [&](double v) { return int(th - tb - std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * (th - tb - tt)); };
    for (std::size_t i = 0; i + 1 < series.size(); ++i) {
      if (!series[i].at("room").is_string()) continue;
      const std::string room = series[i].at("room").get<std::string>();
      const cv::Scalar band = anomalous[room] ? cv::Scalar(235, 215, 200) : cv::Scalar(200, 230, 250);
      cv::rectangle(trace, {tx(series[i].at("t_s").get<double>()), tt}, {tx(series[i + 1].at("t_s").get<double>()), th - tb}, band, cv::FILLED);
      if (i == 0 || !series[i - 1].at("room").is_string() || series[i - 1].at("room").get<std::string>() != room)
        text(trace, kind_of.count(room) ? kind_of[room] : room, {tx(series[i].at("t_s").get<double>()) + 2, tt + 14}, 0.35);
    }
    cv::line(trace, {tl, th - tb}, {tw - 20, th - tb}, kBlack);
    cv::line(trace, {tl, tt}, {tl, th - tb}, kBlack);
    for (double v = lo; v <= hi + 1e-9; v += 0.1) text(trace, fixed(v, 1), {tl - 35, ty(v) + 5});
    for (double t = 0; t <= duration; t += 120) text(trace, std::to_string(int(t)) + " s", {tx(t) - 10, th - tb + 18}, 0.4);
    std::optional<cv::Point> last;
    for (const json& s : series) {
      if (!s.at("ssim").is_number()) {
        last.reset();
        continue;
      }
      const cv::Point p{tx(s.at("t_s").get<double>()), ty(s.at("ssim").get<double>())};
      if (last) cv::line(trace, *last, p, cv::Scalar(120, 60, 20), 2, cv::LINE_AA);
      last = p;
    }
    text(trace, "SSIM over time, " + source->condition + " seed " + std::to_string(source->seed) + " (bands: rooms, blue anomalous, orange plain)",
         {tl, 22}, 0.5);
    write_png(plan.out / "ssim_trace.png", trace);
    written.push_back(plan.out / "ssim_trace.png");
  }

  // Figure 6: one trial's map with its path as vectors coloured by SSIM (low red, high blue).
  if (const TrialResult* mapped = ssim_source(results, true); mapped) {
    const wire::MapSnapshot& map = *mapped->map;
    const auto cells = proto::decode_cells_rle(map.cells_rle(), std::size_t(map.width()) * map.height());
    const int scale = std::max(1, 800 / int(std::max(map.width(), map.height())));
    cv::Mat m(int(map.height()) * scale, int(map.width()) * scale, CV_8UC3);
    for (int y = 0; y < int(map.height()); ++y)
      for (int x = 0; x < int(map.width()); ++x) {
        const std::int8_t v = cells[std::size_t(y) * map.width() + std::size_t(x)];
        const cv::Scalar c = v < 0 ? cv::Scalar(190, 190, 190) : v >= 50 ? kBlack : cv::Scalar(255, 255, 255);
        cv::rectangle(m, {x * scale, (int(map.height()) - 1 - y) * scale}, {(x + 1) * scale - 1, (int(map.height()) - y) * scale - 1}, c, cv::FILLED);
      }
    auto px = [&](double wx, double wy) {
      return cv::Point(int((wx - map.origin_x()) / map.resolution_m() * scale), int(m.rows - (wy - map.origin_y()) / map.resolution_m() * scale));
    };
    double lo = 1.0, hi = 0.0;
    for (const json& s : mapped->report.at("time_series"))
      if (s.at("ssim").is_number()) lo = std::min(lo, s.at("ssim").get<double>()), hi = std::max(hi, s.at("ssim").get<double>());
    const json& series = mapped->report.at("time_series");
    for (std::size_t i = 0; i + 3 < series.size(); i += 3) {
      const json& a = series[i];
      const json& b = series[i + 3];
      if (!a.at("ssim").is_number()) continue;
      cv::arrowedLine(m, px(a.at("x").get<double>(), a.at("y").get<double>()), px(b.at("x").get<double>(), b.at("y").get<double>()),
                      ssim_colour(a.at("ssim").get<double>(), lo, hi), 2, cv::LINE_AA, 0, 0.4);
    }
    // Two lines: a map of the building is narrower than one line of this text.
    text(m, "path coloured by SSIM", {10, 20}, 0.5, cv::Scalar(0, 0, 160));
    text(m, "red " + fixed(lo, 2) + " .. blue " + fixed(hi, 2) + " (" + mapped->condition + " seed " + std::to_string(mapped->seed) + ")", {10, 40}, 0.5,
         cv::Scalar(0, 0, 160));
    write_png(plan.out / "ssim_map.png", m);
    written.push_back(plan.out / "ssim_map.png");
  }
  return written;
}

}  // namespace vemx::experiment
