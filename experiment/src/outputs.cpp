// The experiment's files: the summary as Markdown and JSON, the data of the paper's figures 5-9 as CSV, and
// the figures themselves, drawn from those CSVs by matplotlib (scripts/plot_experiment.py) as PNG and PDF.
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include "vemx/common/atomic_file.hpp"
#include "vemx/common/shipped_data.hpp"
#include "vemx/experiment/experiment.hpp"
#include "vemx/proto/frame.hpp"

namespace vemx::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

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

/// A CSV field: quoted when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string quoted = "\"";
  for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string csv_number(const json& v) {
  if (!v.is_number()) return "";
  std::ostringstream s;
  s.precision(10);
  s << v.get<double>();
  return s.str();
}

struct Pooled {
  long n = 0;
  double sum = 0, sum_sq_within = 0;
  std::vector<std::pair<long, double>> parts;  // (n, mean) for the between-room part
};

/// The trial the SSIM figures show (Figure 6's map, Figure 7's trace; Figure 8 pools its condition's trials):
/// of lstm-inference if it ran, else of the first condition with SSIM; of those, the first with a map streamed
/// in this run, so that Figures 6 and 7 show one trial, else the first.
const TrialResult* ssim_source(const std::vector<TrialResult>& results) {
  for (const char* preferred : {"lstm-inference", "lstm-learning", "vae"})
    for (bool with_map : {true, false})
      for (const auto& r : results)
        if (r.condition == preferred && (!with_map || r.map)) return &r;
  return nullptr;
}

/// Every file write_outputs may write besides the summaries: removed first, so none is left from an earlier run
/// (or --collect) whose data this run has not.
const char* const kFigureFiles[] = {"rooms.csv",        "ssim_by_kind.csv", "ssim_trace.csv",    "forgetting.csv",      "memory_versions.csv",
                                    "ssim_map.csv",     "ssim_map.json",    "ssim_map_grid.png", "rooms.png",           "rooms.pdf",
                                    "ssim_by_kind.png", "ssim_by_kind.pdf", "ssim_trace.png",    "ssim_trace.pdf",      "ssim_map.png",
                                    "ssim_map.pdf",     "forgetting.png",   "forgetting.pdf",    "memory_versions.png", "memory_versions.pdf"};

/// Figure 5's data: rooms explored per condition.
std::string rooms_csv(const json& summary) {
  std::ostringstream csv;
  csv << "condition,trials,anomaly_rooms,plain_rooms,anomaly_share,p_vs_frontier\n";
  for (const auto& c : summary.at("conditions"))
    csv << c.at("condition").get<std::string>() << "," << c.at("trials") << "," << c.at("anomaly_rooms") << "," << c.at("plain_rooms") << ","
        << csv_number(c.at("anomaly_share")) << "," << csv_number(c.at("p_vs_frontier")) << "\n";
  return csv.str();
}

/// Figure 8's data: SSIM per room kind, pooled over the rooms of every trial of the SSIM condition (the
/// standard deviation of all clips: within rooms and between them).
std::string ssim_by_kind_csv(const TrialResult& source, const std::vector<TrialResult>& results) {
  std::map<std::string, Pooled> kinds;
  for (const auto& r : results) {
    if (r.condition != source.condition) continue;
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
  for (const auto& [kind, k] : kinds) {
    const double mean = k.sum / double(k.n);
    double between = 0;
    for (const auto& [n, m] : k.parts) between += n * (m - mean) * (m - mean);
    const double sd = k.n > 1 ? std::sqrt((k.sum_sq_within + between) / double(k.n - 1)) : 0.0;
    csv << source.condition << "," << kind << "," << k.n << "," << mean << "," << sd << "\n";
  }
  return csv.str();
}

/// Figure 7's data: one trial's time series with the room it was in.
std::string ssim_trace_csv(const TrialResult& source) {
  std::map<std::string, std::pair<std::string, bool>> rooms;  // id -> kind, anomalous
  for (const json& room : source.report.at("rooms"))
    rooms[room.at("id").get<std::string>()] = {room.at("kind").get<std::string>(), room.at("anomalous").get<bool>()};
  std::ostringstream csv;
  csv << "condition,seed,t_s,ssim,room,kind,anomalous\n";
  for (const json& s : source.report.at("time_series")) {
    const std::string room = s.at("room").is_string() ? s.at("room").get<std::string>() : "";
    const auto it = rooms.find(room);
    csv << source.condition << "," << source.seed << "," << csv_number(s.at("t_s")) << "," << csv_number(s.at("ssim")) << "," << csv_field(room)
        << "," << (it == rooms.end() ? "" : it->second.first) << "," << (it != rooms.end() && it->second.second ? "true" : "false") << "\n";
  }
  return csv.str();
}

/// Figure 9's data: every lstm-learning trial's forgetting samples.
std::string forgetting_csv(const std::vector<TrialResult>& results) {
  std::ostringstream csv;
  csv << "condition,seed,t_s,after_room,kind,anomalous,held_out_ssim\n";
  for (const auto& r : results)
    for (const json& f : r.report.at("forgetting"))
      csv << r.condition << "," << r.seed << "," << csv_number(f.at("t_s")) << ","
          << (f.at("after_room").is_string() ? csv_field(f.at("after_room").get<std::string>()) : "") << "," << f.at("kind").get<std::string>() << ","
          << (f.at("anomalous").get<bool>() ? "true" : "false") << "," << csv_number(f.at("held_out_ssim")) << "\n";
  return csv.str();
}

}  // namespace

std::optional<std::string> figures_unavailable() {
  // Asked once per process (a Python start-up importing matplotlib, 0.25 s here): the CLI asks before
  // the first trial, write_outputs() again at the end.
  static const std::optional<std::string> why = []() -> std::optional<std::string> {
    if (std::system("/usr/bin/python3 -c 'import matplotlib, numpy' >/dev/null 2>&1") == 0) return std::nullopt;
    return "the figures need Python 3 with matplotlib and numpy, which are not installed (apt install python3-matplotlib); the summary "
           "and the figures' CSVs are written, and `vemx experiment --collect DIR` draws the figures once they are";
  }();
  return why;
}

namespace {

/// Runs the plotting script on OUT; returns the files it wrote (it prints one per line).
std::vector<fs::path> draw_figures(const fs::path& out) {
  const std::string script = shipped_data("plot_experiment.py", VEMX_PLOT_SCRIPT).string();
  const std::string command = "/usr/bin/python3 '" + script + "' '" + out.string() + "' 2>&1";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) throw std::runtime_error("figures: cannot run " + script);
  std::string output;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int status = ::pclose(pipe);
  if (status != 0) throw std::runtime_error("figures: " + script + " failed (python3-matplotlib installed?):\n" + output);
  std::vector<fs::path> written;
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) written.emplace_back(line);
  return written;
}

/// Removes what an earlier run wrote of kFigureFiles.
void remove_earlier_outputs(const fs::path& out) {
  for (const char* name : kFigureFiles) {
    std::error_code ec;
    fs::remove(out / name, ec);
    if (ec) throw std::runtime_error("figures: cannot remove the earlier " + (out / name).string() + ": " + ec.message());
  }
}

/// summary.md's title, where the trials ran (Slurm) and which are missing.
void md_heading(std::ostream& md, const ExperimentPlan& plan, const json& summary) {
  md << "# vemx experiment: " << plan.world << ", " << plan.minutes << " min per trial, seeds";
  for (auto s : plan.seeds) md << " " << s;
  md << "\n\n";
  if (!summary.at("slurm_job_ids").empty()) {
    std::set<std::string> nodes;
    for (const json& t : summary.at("trials"))
      if (t.at("node").is_string()) nodes.insert(t.at("node").get<std::string>());
    md << "Run on Slurm: job";
    for (const json& id : summary.at("slurm_job_ids")) md << " " << id;
    md << "; node" << (nodes.size() == 1 ? "" : "s");
    for (const auto& n : nodes) md << " " << n;
    md << ".\n\n";
  }
  if (!summary.at("missing").empty()) {
    md << "**Partial: " << summary.at("missing").size() << " of " << plan.conditions.size() * plan.seeds.size() << " trials have no report yet:**";
    for (const json& m : summary.at("missing")) md << " " << m.get<std::string>();
    md << ".\n\n";
  }
}

/// The rooms explored per condition, with Fisher's p.
void md_rooms_table(std::ostream& md, const json& summary) {
  md << "| condition | trials | anomaly rooms | plain rooms | anomalous share | first room anomalous | p vs frontier | p vs lstm-inference | "
        "wall time |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : summary.at("conditions")) {
    md << "| " << c.at("condition").get<std::string>() << " | " << c.at("trials") << " | " << c.at("anomaly_rooms") << " | " << c.at("plain_rooms")
       << " | " << (c.at("anomaly_share").is_null() ? "-" : fixed(100 * c.at("anomaly_share").get<double>(), 0) + "%") << " | "
       << c.at("first_room_anomalous") << " of " << c.at("trials_with_a_room") << " | " << p_text(c.at("p_vs_frontier")) << " | "
       << p_text(c.at("p_vs_lstm_inference")) << " | " << fixed(c.at("wall_time_s").get<double>(), 0) << " s |\n";
  }
  md << "\np: Fisher's exact test (two-sided) of anomaly vs plain rooms explored, against the named condition.\n";
}

/// Coverage and the time in rooms of each kind, per condition.
void md_time_in_rooms_table(std::ostream& md, const json& summary) {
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
}

/// The learners' held-out SSIM at the start and after rooms, where a condition measured forgetting.
void md_forgetting_table(std::ostream& md, const json& summary) {
  bool any_forgetting = false;
  for (const auto& c : summary.at("conditions")) any_forgetting |= !c.at("forgetting").is_null();
  if (!any_forgetting) return;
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

/// The shared memory's versions, where the experiment had one.
void md_memory_section(std::ostream& md, const json& summary) {
  if (!summary.contains("memory")) return;
  md << "\n## Memory `" << summary.at("memory").at("name").get<std::string>()
     << "`\n\nIts versions, oldest first: the lstm-learning trials learnt into it one after another.\n\n"
        "| version | reason | trial | seed | steps | clips learnt | held-out SSIM | rooms explored (anomalous / plain) |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const json& v : summary.at("memory").at("versions")) {
    md << "| " << v.at("version") << " | " << v.at("reason").get<std::string>() << " | "
       << (v.at("trial_id").get<std::string>().empty() ? "-" : v.at("trial_id").get<std::string>()) << " | "
       << (v.at("seed").is_null() ? "-" : v.at("seed").dump()) << " | " << v.at("steps") << " | " << v.at("clips_learned") << " | "
       << (v.at("held_out_ssim").is_null() ? "-" : fixed(v.at("held_out_ssim").get<double>(), 4)) << " | "
       << (v.at("anomaly_rooms").is_null() ? "-" : v.at("anomaly_rooms").dump() + " / " + v.at("plain_rooms").dump()) << " |\n";
  }
}

/// Each condition's checkpoints and curiosity thresholds.
void md_checkpoints_section(std::ostream& md, const json& summary) {
  md << "\n## Checkpoints\n\n| condition | sha256 at the start of its trials | curiosity threshold |\n| --- | --- | --- |\n";
  for (const auto& c : summary.at("conditions")) {
    std::string ids, thresholds;
    for (const auto& id : c.at("model_ids")) ids += (ids.empty() ? "`" : ", `") + id.get<std::string>() + "`";
    for (const auto& t : c.at("ssim_thresholds")) thresholds += (thresholds.empty() ? "" : ", ") + t.get<std::string>();
    md << "| " << c.at("condition").get<std::string>() << " | " << (ids.empty() ? "none" : ids) << " | " << (thresholds.empty() ? "-" : thresholds)
       << " |\n";
  }
}

/// The settings overridden (--set) and every effective one.
void md_settings_section(std::ostream& md, const ExperimentPlan& plan, const json& summary) {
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
}

/// Every trial: its rooms and where it ran.
void md_trials_section(std::ostream& md, const json& summary) {
  md << "\n## Trials\n\n| condition | seed | rooms explored | anomalous | ran on |\n| --- | --- | --- | --- | --- |\n";
  for (const json& t : summary.at("trials")) {
    std::string where = t.at("trial_id").is_string() ? "server, trial " + t.at("trial_id").get<std::string>() : "-";
    if (t.at("slurm_job_id").is_number())
      where = (t.at("node").is_string() ? t.at("node").get<std::string>() : std::string("?")) + ", Slurm task " + t.at("slurm_job_id").dump() + "_" +
              t.at("slurm_array_task_id").dump();
    md << "| " << t.at("condition").get<std::string>() << " | " << t.at("seed") << " | " << t.at("rooms_explored") << " | " << t.at("anomaly_rooms")
       << " | " << where << " |\n";
  }
}

/// summary.md: the summary for people.
std::string summary_md(const ExperimentPlan& plan, const json& summary) {
  std::ostringstream md;
  md_heading(md, plan, summary);
  md_rooms_table(md, summary);
  md_time_in_rooms_table(md, summary);
  md_forgetting_table(md, summary);
  md_memory_section(md, summary);
  md_checkpoints_section(md, summary);
  md_settings_section(md, plan, summary);
  md_trials_section(md, summary);
  return md.str();
}

/// Figure 9 across trials: the shared memory's held-out SSIM per version, with the rooms of the trial behind each.
std::string memory_versions_csv(const json& memory) {
  std::ostringstream csv;
  csv << "version,reason,trial_id,seed,steps,clips_learned,held_out_ssim,anomaly_rooms,plain_rooms,model_id\n";
  for (const json& v : memory.at("versions"))
    csv << v.at("version") << "," << v.at("reason").get<std::string>() << "," << v.at("trial_id").get<std::string>() << ","
        << (v.at("seed").is_null() ? "" : std::to_string(v.at("seed").get<std::uint64_t>())) << "," << v.at("steps") << "," << v.at("clips_learned")
        << "," << csv_number(v.at("held_out_ssim")) << "," << (v.at("anomaly_rooms").is_null() ? "" : v.at("anomaly_rooms").dump()) << ","
        << (v.at("plain_rooms").is_null() ? "" : v.at("plain_rooms").dump()) << "," << v.at("model_id").get<std::string>() << "\n";
  return csv.str();
}

/// Whether a CSV has more than its header line.
bool has_rows(const std::string& csv) { return csv.find('\n') + 1 < csv.size(); }

/// Figure 6's data: the last streamed map of one trial as a grey image (black walls, white free, grey
/// unknown; north up), where it lies, and that trial's path with its SSIM. Returns the files written.
std::vector<fs::path> write_ssim_map(const fs::path& out, const TrialResult& mapped) {
  const wire::MapSnapshot& map = *mapped.map;
  const auto cells = proto::decode_cells_rle(map.cells_rle(), std::size_t(map.width()) * map.height());
  cv::Mat grid(int(map.height()), int(map.width()), CV_8UC1);
  for (int y = 0; y < int(map.height()); ++y)
    for (int x = 0; x < int(map.width()); ++x) {
      const std::int8_t v = cells[std::size_t(y) * map.width() + std::size_t(x)];
      grid.at<std::uint8_t>(int(map.height()) - 1 - y, x) = v < 0 ? 190 : v >= 50 ? 0 : 255;
    }
  std::vector<unsigned char> png;
  cv::imencode(".png", grid, png);
  write_file_atomically(out / "ssim_map_grid.png", std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  const json meta = {{"condition", mapped.condition},      {"seed", mapped.seed},  {"origin_x", map.origin_x()}, {"origin_y", map.origin_y()},
                     {"resolution_m", map.resolution_m()}, {"width", map.width()}, {"height", map.height()}};
  write_text(out / "ssim_map.json", meta.dump(2) + "\n");
  std::ostringstream csv;
  csv << "t_s,x,y,yaw,ssim\n";
  for (const json& s : mapped.report.at("time_series"))
    csv << csv_number(s.at("t_s")) << "," << csv_number(s.at("x")) << "," << csv_number(s.at("y")) << "," << csv_number(s.at("yaw")) << ","
        << csv_number(s.at("ssim")) << "\n";
  write_text(out / "ssim_map.csv", csv.str());
  return {out / "ssim_map_grid.png", out / "ssim_map.json", out / "ssim_map.csv"};
}

}  // namespace

std::vector<fs::path> write_outputs(const ExperimentPlan& plan, const std::vector<TrialResult>& results, const json& summary) {
  std::vector<fs::path> written;
  auto write = [&](const char* name, const std::string& data) {
    write_text(plan.out / name, data);
    written.push_back(plan.out / name);
  };
  fs::create_directories(plan.out);
  remove_earlier_outputs(plan.out);
  write("summary.json", summary.dump(2) + "\n");
  write("summary.md", summary_md(plan, summary));
  write("rooms.csv", rooms_csv(summary));
  const TrialResult* source = ssim_source(results);
  if (source) {
    const std::string by_kind = ssim_by_kind_csv(*source, results);
    if (has_rows(by_kind)) write("ssim_by_kind.csv", by_kind);  // a room with SSIM
    write("ssim_trace.csv", ssim_trace_csv(*source));
  }
  const std::string forgetting = forgetting_csv(results);
  if (has_rows(forgetting)) write("forgetting.csv", forgetting);
  if (summary.contains("memory")) write("memory_versions.csv", memory_versions_csv(summary.at("memory")));
  if (source && source->map)
    for (fs::path& file : write_ssim_map(plan.out, *source)) written.push_back(std::move(file));
  if (!figures_unavailable())
    for (fs::path& figure : draw_figures(plan.out)) written.push_back(std::move(figure));
  return written;
}

}  // namespace vemx::experiment
