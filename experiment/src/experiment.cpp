#include "vemx/experiment/experiment.hpp"
#include "vemx/common/conditions.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "vemx/common/atomic_file.hpp"
#include "vemx/experiment/fisher.hpp"

namespace vemx::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::uint64_t parse_seed(const std::string& text) {
  std::uint64_t v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size())
    throw std::invalid_argument("--seeds: '" + text + "' is not an integer in [0, " + std::to_string(std::numeric_limits<std::uint64_t>::max()) +
                                "]");
  return v;
}

void write_file(const fs::path& path, const std::string& data) {
  fs::create_directories(path.parent_path());
  write_file_atomically(path, data);
}

}  // namespace

std::vector<std::uint64_t> parse_seeds(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');) {
    const auto dash = part.find('-', 1);  // "-1" is a negative seed, refused as one, not a range
    if (dash == std::string::npos) {
      seeds.push_back(parse_seed(part));
      continue;
    }
    const std::uint64_t first = parse_seed(part.substr(0, dash)), last = parse_seed(part.substr(dash + 1));
    if (last < first) throw std::invalid_argument("--seeds: '" + part + "' is an empty range");
    if (last - first >= 100000) throw std::invalid_argument("--seeds: '" + part + "' has more than 100000 seeds");
    for (std::uint64_t s = first; s <= last; ++s) seeds.push_back(s);
  }
  if (seeds.empty()) throw std::invalid_argument("--seeds: no seeds in '" + text + "'");
  std::set<std::uint64_t> unique(seeds.begin(), seeds.end());
  if (unique.size() != seeds.size()) throw std::invalid_argument("--seeds: '" + text + "' names a seed twice");
  return seeds;
}

std::vector<std::string> parse_conditions(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string c; std::getline(ss, c, ',');) {
    if (!find_condition(c)) throw std::invalid_argument("--conditions: unknown condition '" + c + "' (known: " + condition_names() + ")");
    if (std::find(out.begin(), out.end(), c) != out.end()) throw std::invalid_argument("--conditions: '" + c + "' is named twice");
    out.push_back(c);
  }
  if (out.empty()) throw std::invalid_argument("--conditions: none given");
  return out;
}

std::string trial_name(const std::string& condition, std::uint64_t seed) { return condition + "-seed" + std::to_string(seed); }

fs::path trial_dir(const ExperimentPlan& plan, const std::string& name) { return plan.out / "trials" / name; }

fs::path trial_dir(const ExperimentPlan& plan, const std::string& condition, std::uint64_t seed) {
  return trial_dir(plan, trial_name(condition, seed));
}

void write_plan(const ExperimentPlan& plan) {
  json trials = json::array();
  for (const auto& condition : plan.conditions)
    for (std::uint64_t seed : plan.seeds)
      trials.push_back({{"index", trials.size()},
                        {"condition", condition},
                        {"seed", seed},
                        {"dir", fs::relative(trial_dir(plan, condition, seed), plan.out).string()}});
  const json doc = {{"plan_version", 1},       {"backend", plan.backend},       {"world", plan.world},
                    {"minutes", plan.minutes}, {"conditions", plan.conditions}, {"seeds", plan.seeds},
                    {"options", plan.options}, {"memory", plan.memory},         {"trials", trials}};
  write_file(plan.out / "plan.json", doc.dump(2) + "\n");
}

ExperimentPlan read_plan(const fs::path& dir) {
  const fs::path file = dir / "plan.json";
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file.string() + ": cannot be read (is " + dir.string() + " a vemx experiment's folder?)");
  const json doc = json::parse(in, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) throw std::invalid_argument(file.string() + ": not JSON");
  auto field = [&](const char* name, json::value_t type) -> const json& {
    if (!doc.contains(name)) throw std::invalid_argument(file.string() + ": no field '" + name + "'");
    const json& v = doc.at(name);
    const bool ok = v.type() == type || (type == json::value_t::number_float && v.is_number());
    if (!ok) throw std::invalid_argument(file.string() + ": field '" + name + "' has the wrong type (" + v.type_name() + ")");
    return v;
  };
  ExperimentPlan plan;
  plan.out = dir;
  try {
    if (field("plan_version", json::value_t::number_unsigned).get<int>() != 1)
      throw std::invalid_argument(file.string() + ": field 'plan_version' is " + doc.at("plan_version").dump() + "; this vemx reads version 1");
    plan.backend = field("backend", json::value_t::string).get<std::string>();
    plan.world = field("world", json::value_t::string).get<std::string>();
    plan.minutes = field("minutes", json::value_t::number_float).get<double>();
    plan.conditions = field("conditions", json::value_t::array).get<std::vector<std::string>>();
    plan.seeds = field("seeds", json::value_t::array).get<std::vector<std::uint64_t>>();
    plan.options = field("options", json::value_t::object).get<std::map<std::string, std::string>>();
    plan.memory = field("memory", json::value_t::string).get<std::string>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(file.string() + ": " + e.what());
  }
  return plan;
}

Collected collect_reports(const ExperimentPlan& plan) {
  Collected out;
  // A report without its settings (from a vemx before report schema 4) counts as missing, since what it ran
  // with cannot be told; so does one cut short.
  for (const auto& condition : plan.conditions)
    for (std::uint64_t seed : plan.seeds) {
      if (std::ifstream in{trial_dir(plan, condition, seed) / "report.json"}) {
        TrialResult r{condition, seed, "", json::parse(in, nullptr, false), std::nullopt, nullptr};
        if (!r.report.is_discarded() && r.report.contains("summary") && r.report.contains("settings")) {
          if (std::ifstream p{trial_dir(plan, condition, seed) / "placement.json"}) {
            r.placement = json::parse(p, nullptr, false);
            if (!r.placement.is_object()) r.placement = nullptr;
            if (r.placement.contains("trial_id") && r.placement.at("trial_id").is_string()) r.trial_id = r.placement.at("trial_id");
          }
          if (std::ifstream m{trial_dir(plan, condition, seed) / "map_snapshot.pb", std::ios::binary}) {
            wire::MapSnapshot map;
            if (map.ParseFromIstream(&m)) r.map = std::move(map);  // one that cannot be read: no Figure 6 of it
          }
          out.results.push_back(std::move(r));
          continue;
        }
      }
      out.missing.push_back(trial_name(condition, seed));
    }
  return out;
}

namespace {

/// A number as a person writes it: 2, 0.5, 1e-05.
std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Two settings' values alike: the same text, or the same number written two ways ("2" and "2.0").
bool same_value(const std::string& a, const std::string& b) {
  if (a == b) return true;
  auto number = [](const std::string& text, double& v) {
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    return !text.empty() && r.ec == std::errc() && r.ptr == text.data() + text.size();
  };
  double x = 0, y = 0;
  return number(a, x) && number(b, y) && x == y;
}

}  // namespace

std::vector<SettingChange> resume_changes(const ExperimentPlan& asked) {
  const Collected earlier = collect_reports(asked);
  std::vector<SettingChange> changes;
  if (earlier.results.empty()) return changes;  // nothing would be reused
  auto add = [&](SettingChange c) {
    for (const auto& known : changes)
      if (known.setting == c.setting) return;
    changes.push_back(std::move(c));
  };
  if (fs::exists(asked.out / "plan.json")) {
    const ExperimentPlan then = read_plan(asked.out);
    if (then.world != asked.world) add({"--world", then.world, asked.world});
    if (then.minutes != asked.minutes) add({"--minutes", number_text(then.minutes), number_text(asked.minutes)});
    for (const auto& [name, value] : then.options) {
      const auto now = asked.options.find(name);
      if (now == asked.options.end() || !same_value(now->second, value))
        add({"--set " + name, value, now == asked.options.end() ? "not set" : now->second});
    }
    for (const auto& [name, value] : asked.options)
      if (!then.options.count(name)) add({"--set " + name, "not set", value});
    if (then.memory != asked.memory) add({"--memory", then.memory.empty() ? "none" : then.memory, asked.memory.empty() ? "none" : asked.memory});
  }
  // The reports themselves, for a folder whose plan.json an earlier vemx rewrote without looking.
  for (const TrialResult& r : earlier.results) {
    const std::string where = " (" + fs::relative(trial_dir(asked, r.condition, r.seed), asked.out).string() + "/report.json)";
    const json& summary = r.report.at("summary");
    if (summary.contains("world") && summary.at("world").is_string() && summary.at("world").get<std::string>() != asked.world)
      add({"--world", summary.at("world").get<std::string>() + where, asked.world});
    if (summary.contains("sim_time_s") && summary.at("sim_time_s").is_number() && summary.at("sim_time_s").get<double>() > asked.minutes * 60.0 + 1.0)
      add({"--minutes", "at least " + number_text(std::floor(summary.at("sim_time_s").get<double>() / 6.0) / 10.0) + where,
           number_text(asked.minutes)});
    const json& settings = r.report.at("settings");
    for (const auto& [name, value] : asked.options)
      if (settings.is_object() && settings.contains(name) && settings.at(name).is_string() &&
          !same_value(settings.at(name).get<std::string>(), value))
        add({"--set " + name, settings.at(name).get<std::string>() + where, value});
  }
  return changes;
}

std::vector<TrialResult> run_experiment(client::Client& client, const ExperimentPlan& plan, int parallel,
                                        const std::function<void(const Progress&)>& progress, const std::function<bool()>& interrupted) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  struct Job {
    std::string condition;
    std::uint64_t seed;
  };
  // Trials whose report an earlier run left are taken as they are (that is how an experiment resumes).
  Collected earlier = collect_reports(plan);
  std::vector<TrialResult> results = std::move(earlier.results);
  std::deque<Job> todo;
  for (const auto& condition : plan.conditions)
    for (std::uint64_t seed : plan.seeds)
      if (std::find(earlier.missing.begin(), earlier.missing.end(), trial_name(condition, seed)) != earlier.missing.end())
        todo.push_back({condition, seed});
  const std::size_t total = plan.conditions.size() * plan.seeds.size();
  if (!plan.memory.empty()) {
    try {
      client.memory_history(plan.memory);
    } catch (const client::RemoteError& e) {
      if (e.code() != wire::NOT_FOUND) throw;
      client.create_memory(plan.memory, "baseline-convlstm");
    }
  }
  auto on_memory = [&](const Job& job) { return !plan.memory.empty() && find_condition(job.condition)->learning; };  // the learning trials

  // Every end and the maps of every trial, streamed from before the first start so none is missed.
  std::mutex mutex;
  std::condition_variable woken;
  std::deque<wire::TrialEvent> ends;
  std::map<std::string, wire::MapSnapshot> maps;
  client.on_event([&](const wire::TrialEvent& e) {
    std::lock_guard lock(mutex);
    if (e.has_end()) {
      ends.push_back(e);
      woken.notify_all();
    } else if (e.has_map()) {
      maps[e.trial_id()] = e.map();
    }
  });
  // The handler above refers to this frame: take it back however this function is left.
  struct Unhook {
    client::Client& c;
    ~Unhook() { c.on_event(nullptr); }
  } unhook{client};
  client.subscribe("", {wire::EVENTS, wire::MAP}, 1.0);

  std::map<std::string, Job> running;  // trial id -> job
  auto report_progress = [&] {
    Progress p{results.size(), total, {}, std::chrono::duration<double>(Clock::now() - start).count()};
    for (const auto& [id, job] : running) p.running.push_back(job.condition + " seed " + std::to_string(job.seed));
    progress(p);
  };
  bool stopping = false;
  if (todo.empty()) report_progress();  // otherwise once the first trial is started, so a refusal comes before any bar
  while (!todo.empty() || !running.empty()) {
    if (!stopping && interrupted()) {
      stopping = true;
      for (const auto& [id, job] : running) {
        try {
          client.stop_trial(id);
        } catch (const client::RemoteError&) {  // it ended meanwhile
        }
      }
    }
    while (!stopping && !todo.empty() && int(running.size()) < parallel) {
      // One learner per memory at a time: its next trial waits for the one running (others go ahead).
      const bool learner_running = std::any_of(running.begin(), running.end(), [&](const auto& r) { return on_memory(r.second); });
      const auto next = std::find_if(todo.begin(), todo.end(), [&](const Job& j) { return !(learner_running && on_memory(j)); });
      if (next == todo.end()) break;
      const Job job = *next;
      todo.erase(next);
      wire::StartTrial s;
      s.set_world(plan.world);
      s.set_condition(job.condition);
      s.set_seed(job.seed);
      s.set_minutes(plan.minutes);
      for (const auto& [k, v] : plan.options) (*s.mutable_options())[k] = v;
      if (on_memory(job)) s.set_memory(plan.memory);
      running[client.start_trial(s).trial_id()] = job;
      report_progress();
    }
    if (running.empty()) break;
    if (!client.connected()) throw client::ConnectionError("connection lost: " + client.failure());
    wire::TrialEvent end;
    {
      std::unique_lock lock(mutex);
      woken.wait_for(lock, std::chrono::milliseconds(200), [&] { return !ends.empty(); });
      if (ends.empty()) continue;
      end = ends.front();
      ends.pop_front();
    }
    const auto it = running.find(end.trial_id());
    if (it == running.end()) continue;  // someone else's trial
    const Job job = it->second;
    running.erase(it);
    if (end.end().state() == "finished") {
      const client::ReportFiles files = client.get_report(end.trial_id(), true);
      const fs::path dir = trial_dir(plan, job.condition, job.seed);
      const json placement = {{"backend", "server"}, {"trial_id", end.trial_id()}};
      TrialResult r{job.condition, job.seed, end.trial_id(), json::parse(files.files.at("report.json")), std::nullopt, placement};
      {
        std::lock_guard lock(mutex);
        if (const auto m = maps.find(end.trial_id()); m != maps.end()) r.map = m->second;
      }
      // Its streamed map before its report, so that a report is never read back with an earlier trial's map.
      if (r.map)
        write_file(dir / "map_snapshot.pb", r.map->SerializeAsString());
      else
        fs::remove(dir / "map_snapshot.pb");
      write_file(dir / "map.png", files.files.at("map.png"));
      write_file(dir / "report.json", files.files.at("report.json"));
      write_file(dir / "placement.json", placement.dump(2) + "\n");
      results.push_back(std::move(r));
    } else if (!stopping) {
      std::string why = end.end().state();
      for (const auto& t : client.list_trials())
        if (t.trial_id() == end.trial_id() && !t.error().empty()) why += ": " + t.error();
      throw std::runtime_error("trial " + end.trial_id() + " (" + job.condition + ", seed " + std::to_string(job.seed) + ") ended " + why);
    }
    report_progress();
  }
  // Plan order, so summaries and figures do not depend on which trial finished first.
  std::vector<TrialResult> ordered;
  for (const auto& condition : plan.conditions)
    for (std::uint64_t seed : plan.seeds)
      for (auto& r : results)
        if (r.condition == condition && r.seed == seed) ordered.push_back(std::move(r));
  return ordered;
}

json summarize(const ExperimentPlan& plan, const std::vector<TrialResult>& results, const std::vector<wire::MemoryVersion>& memory_versions,
               const std::vector<std::string>& missing) {
  struct Mean {
    double sum = 0.0;
    int n = 0;
    void add(double v) { sum += v, ++n; }
    json value() const { return n ? json(sum / n) : json(nullptr); }
  };
  struct Counts {
    int trials = 0, anomaly = 0, plain = 0, first_anomalous = 0, first_rooms = 0;
    double wall_s = 0.0, sim_s = 0.0, coverage_m2 = 0.0;
    std::map<std::string, double> time_in_kind_s;  // summed over the trials
    Mean held_out_start, held_out_after_anomalous, held_out_after_plain;
    std::vector<std::string> model_ids;  // the checkpoints the trials started with, in order of first use
    std::set<std::string> thresholds;    // the curiosity thresholds its trials used (each checkpoint has its own)
  };
  std::map<std::string, Counts> counts;
  std::map<std::string, std::set<std::string>> setting_values;  // every value each setting took in any trial
  for (const auto& r : results) {
    Counts& c = counts[r.condition];
    ++c.trials;
    const json& s = r.report.at("summary");
    const std::string model_id = s.at("model_id").get<std::string>();
    if (!model_id.empty() && std::find(c.model_ids.begin(), c.model_ids.end(), model_id) == c.model_ids.end()) c.model_ids.push_back(model_id);
    if (!model_id.empty()) c.thresholds.insert(r.report.at("settings").at("curiosity.ssim_threshold").get<std::string>());
    for (const auto& [name, value] : r.report.at("settings").items()) setting_values[name].insert(value.get<std::string>());
    c.anomaly += s.at("anomaly_rooms_explored").get<int>();
    c.plain += s.at("rooms_explored").get<int>() - s.at("anomaly_rooms_explored").get<int>();
    c.wall_s += s.at("wall_time_s").get<double>();
    c.sim_s += s.at("sim_time_s").get<double>();
    c.coverage_m2 += s.at("coverage_m2").get<double>();
    for (const json& room : r.report.at("rooms")) c.time_in_kind_s[room.at("kind").get<std::string>()] += room.at("time_inside_s").get<double>();
    for (const json& f : r.report.at("forgetting")) {
      const double v = f.at("held_out_ssim").get<double>();
      if (f.at("after_room").is_null())
        c.held_out_start.add(v);
      else if (f.at("anomalous").get<bool>())
        c.held_out_after_anomalous.add(v);
      else
        c.held_out_after_plain.add(v);
    }
    // The first room explored (rooms are listed in the order they were entered; the first explored one counts).
    for (const json& room : r.report.at("rooms"))
      if (room.at("explored").get<bool>()) {
        ++c.first_rooms;
        c.first_anomalous += room.at("anomalous").get<bool>();
        break;
      }
  }
  // The effective settings: those every trial ran with, and any that differed between trials (a resumed
  // experiment whose earlier trials ran on a server with other defaults).
  json settings = json::object(), differing = json::object();
  for (const auto& [name, values] : setting_values) {
    if (values.size() == 1)
      settings[name] = *values.begin();
    else
      differing[name] = values;
  }
  // Each trial and where it ran: the node and Slurm job of a Slurm task (null on a server).
  json trials = json::array();
  std::set<std::uint64_t> job_ids;
  for (const auto& r : results) {
    const json& s = r.report.at("summary");
    auto placed = [&](const char* key) { return r.placement.is_object() && r.placement.contains(key) ? r.placement.at(key) : json(nullptr); };
    if (placed("slurm_job_id").is_number_unsigned()) job_ids.insert(placed("slurm_job_id").get<std::uint64_t>());
    trials.push_back({{"condition", r.condition},
                      {"seed", r.seed},
                      {"trial_id", r.trial_id.empty() ? json(nullptr) : json(r.trial_id)},
                      {"rooms_explored", s.at("rooms_explored")},
                      {"anomaly_rooms", s.at("anomaly_rooms_explored")},
                      {"node", placed("node")},
                      {"slurm_job_id", placed("slurm_job_id")},
                      {"slurm_array_task_id", placed("slurm_array_task_id")}});
  }
  json out = {{"world", plan.world},         {"minutes", plan.minutes},  {"seeds", plan.seeds},
              {"backend", plan.backend},     {"slurm_job_ids", job_ids}, {"missing", missing},
              {"options", plan.options},     {"settings", settings},     {"settings_differing", differing},
              {"conditions", json::array()}, {"trials", trials}};
  auto p_against = [&](const Counts& c, const std::string& other) -> json {
    const auto it = counts.find(other);
    if (it == counts.end()) return nullptr;
    return fisher_exact_two_sided(c.anomaly, c.plain, it->second.anomaly, it->second.plain);
  };
  // Mean seconds per trial spent inside rooms of each kind (the noisy-TV check: time at the screen).
  auto time_per_trial = [](const Counts& c) {
    json kinds = json::object();
    for (const auto& [kind, seconds] : c.time_in_kind_s) kinds[kind] = seconds / c.trials;
    return kinds;
  };
  // The learner's held-out SSIM (lstm-learning): at the start, after leaving anomalous and plain rooms.
  auto forgetting = [](const Counts& c) -> json {
    if (c.held_out_start.n == 0) return nullptr;
    return {{"held_out_ssim_start", c.held_out_start.value()},
            {"held_out_ssim_after_anomalous_room", c.held_out_after_anomalous.value()},
            {"held_out_ssim_after_plain_room", c.held_out_after_plain.value()},
            {"rooms_left_anomalous", c.held_out_after_anomalous.n},
            {"rooms_left_plain", c.held_out_after_plain.n}};
  };
  for (const auto& condition : plan.conditions) {
    const Counts& c = counts[condition];
    const int rooms = c.anomaly + c.plain;
    out["conditions"].push_back({{"condition", condition},
                                 {"trials", c.trials},
                                 {"anomaly_rooms", c.anomaly},
                                 {"plain_rooms", c.plain},
                                 {"anomaly_share", rooms ? json(double(c.anomaly) / rooms) : json(nullptr)},
                                 {"first_room_anomalous", c.first_anomalous},
                                 {"trials_with_a_room", c.first_rooms},
                                 {"p_vs_frontier", condition == "frontier" ? json(nullptr) : p_against(c, "frontier")},
                                 {"p_vs_lstm_inference", condition == "lstm-inference" ? json(nullptr) : p_against(c, "lstm-inference")},
                                 {"wall_time_s", c.wall_s},
                                 {"sim_time_s", c.sim_s},
                                 {"coverage_m2_mean", c.trials ? json(c.coverage_m2 / c.trials) : json(nullptr)},
                                 {"time_in_rooms_by_kind_s", time_per_trial(c)},
                                 {"model_ids", c.model_ids},
                                 {"ssim_thresholds", c.thresholds},
                                 {"forgetting", forgetting(c)}});
  }
  if (!plan.memory.empty()) {
    json versions = json::array();
    for (const wire::MemoryVersion& v : memory_versions) {
      json row = client::to_json(v);
      row.update({{"seed", nullptr}, {"anomaly_rooms", nullptr}, {"plain_rooms", nullptr}});
      for (const auto& r : results)
        if (!v.trial_id().empty() && r.trial_id == v.trial_id()) {
          const json& s = r.report.at("summary");
          row["seed"] = r.seed;
          row["anomaly_rooms"] = s.at("anomaly_rooms_explored");
          row["plain_rooms"] = s.at("rooms_explored").get<int>() - s.at("anomaly_rooms_explored").get<int>();
        }
      versions.push_back(std::move(row));
    }
    out["memory"] = {{"name", plan.memory}, {"versions", versions}};
  }
  return out;
}

}  // namespace vemx::experiment
