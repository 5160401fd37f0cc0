#include "vemx/experiment/slurm.hpp"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "vemx/common/atomic_file.hpp"
#include "vemx/common/clock.hpp"

extern char** environ;

namespace vemx::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Starts argv (looked up on PATH unless it holds a slash) with `actions`; returns the pid, or 0 with the
/// error number in `error`.
pid_t spawn(const std::vector<std::string>& argv, const posix_spawn_file_actions_t* actions, int& error) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  error = ::posix_spawnp(&pid, argv[0].c_str(), actions, nullptr, args.data(), environ);
  return error == 0 ? pid : 0;
}

/// Waits for a child; its exit status, or 128 + the signal that ended it (as a shell reports it).
int wait_for_exit(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

struct CommandResult {
  int exit_code = 0;
  std::string out, err;
};

/// Runs argv (looked up on PATH) with its stdout and stderr captured; throws std::runtime_error naming the
/// command when it cannot be started (not installed: this is not a Slurm submit host).
CommandResult run_command(const std::vector<std::string>& argv) {
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0) throw std::runtime_error(argv[0] + ": pipe: " + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  int spawned = 0;
  const pid_t pid = spawn(argv, &actions, spawned);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (spawned != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw std::runtime_error(argv[0] + ": cannot be run (" + std::strerror(spawned) + "): Slurm's commands must be on PATH (Debian: slurm-client)");
  }
  CommandResult result;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  for (int open = 2; open > 0;) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buffer[4096];
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, std::size_t(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open;
      }
    }
  }
  result.exit_code = wait_for_exit(pid);
  return result;
}

std::string trimmed(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
  return s;
}

std::string quoted_for_sh(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

json read_json(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return nullptr;
  json j = json::parse(in, nullptr, false);
  return j.is_discarded() ? json(nullptr) : j;
}

constexpr int kReportGracePolls = 5;
constexpr int kSqueueAttempts = 5;  // squeue failing this many polls in a row ends the follow (the job goes on)

/// Whether a trial's report is in OUT (the follow loop's cheap test; collect_reports parses them once at the end).
bool has_report(const ExperimentPlan& plan, const std::string& name) { return fs::exists(trial_dir(plan, name) / "report.json"); }

/// A job submitted for OUT, as OUT/slurm/jobs.json keeps it: its trials by array task id.
struct JobRecord {
  std::uint64_t job_id = 0;
  std::string submission;           // relative to OUT
  std::vector<std::string> trials;  // index = array task id
  bool ended = false;               // seen with no task left queued or running
};

fs::path jobs_file(const ExperimentPlan& plan) { return plan.out / "slurm" / "jobs.json"; }

std::vector<JobRecord> read_jobs(const ExperimentPlan& plan) {
  std::vector<JobRecord> jobs;
  const json doc = read_json(jobs_file(plan));
  if (!doc.is_array()) return jobs;
  for (const json& j : doc)
    jobs.push_back({j.at("job_id").get<std::uint64_t>(), j.at("submission").get<std::string>(), j.at("trials").get<std::vector<std::string>>(),
                    j.at("ended").get<bool>()});
  return jobs;
}

void write_jobs(const ExperimentPlan& plan, const std::vector<JobRecord>& jobs) {
  json doc = json::array();
  for (const auto& j : jobs) doc.push_back({{"job_id", j.job_id}, {"submission", j.submission}, {"trials", j.trials}, {"ended", j.ended}});
  write_file_atomically(jobs_file(plan), doc.dump(2) + "\n");
}

/// A task's log in OUT/slurm/logs: JOB_TASK.log (sbatch's --output pattern is log_name("%A", "%a")).
fs::path logs_dir(const fs::path& slurm_dir) { return slurm_dir / "logs"; }
std::string log_name(const std::string& job, const std::string& task) { return job + "_" + task + ".log"; }
fs::path task_log(const fs::path& slurm_dir, std::uint64_t job_id, std::size_t task_id) {
  return logs_dir(slurm_dir) / log_name(std::to_string(job_id), std::to_string(task_id));
}

struct TaskState {
  std::string state, node;
};
/// The key under which query_tasks reports tasks Slurm still lists as one range.
constexpr std::size_t kUnsplitTasks = std::size_t(-1);

bool is_terminal(const std::string& state) {
  static const std::set<std::string> terminal = {"COMPLETED",     "FAILED",    "CANCELLED", "TIMEOUT",  "NODE_FAIL",
                                                 "OUT_OF_MEMORY", "PREEMPTED", "BOOT_FAIL", "DEADLINE", "SPECIAL_EXIT"};
  return terminal.count(state) > 0;
}

/// squeue's view of a job's tasks, finished ones included while slurmctld still remembers them (MinJobAge);
/// tasks it still lists as one range come under kUnsplitTasks; nullopt once it has forgotten the job.
std::optional<std::map<std::size_t, TaskState>> query_tasks(std::uint64_t job_id) {
  const CommandResult r = run_command({"squeue", "--noheader", "--array", "--states=all", "--jobs=" + std::to_string(job_id), "--format=%K|%T|%N"});
  if (r.exit_code != 0) {
    if (r.err.find("Invalid job id") != std::string::npos) return std::nullopt;
    throw std::runtime_error("squeue --jobs=" + std::to_string(job_id) + " failed (exit " + std::to_string(r.exit_code) + "): " + trimmed(r.err));
  }
  std::map<std::size_t, TaskState> tasks;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    const auto a = line.find('|'), b = line.find('|', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    std::size_t id = kUnsplitTasks;  // a task range squeue did not split ("0-3%2"): pending, no task of it started
    try {
      id = std::stoul(line.substr(0, a));
    } catch (const std::exception&) {
    }
    tasks[id] = {line.substr(a + 1, b - a - 1), trimmed(line.substr(b + 1))};
  }
  return tasks;
}

/// sacct's view of a finished job's tasks where accounting storage exists (it is optional in Slurm): state,
/// node and exit code. Empty where sacct cannot answer.
std::map<std::size_t, std::pair<TaskState, std::optional<int>>> account_tasks(std::uint64_t job_id) {
  std::map<std::size_t, std::pair<TaskState, std::optional<int>>> tasks;
  CommandResult r;
  try {
    r = run_command(
        {"sacct", "--noheader", "--parsable2", "--allocations", "--jobs=" + std::to_string(job_id), "--format=JobID,State,ExitCode,NodeList"});
  } catch (const std::runtime_error&) {
    return tasks;
  }
  if (r.exit_code != 0) return tasks;  // "Slurm accounting storage is disabled"
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string part; std::getline(ss, part, '|');) f.push_back(part);
    const auto underscore = f.empty() ? std::string::npos : f[0].find('_');
    if (f.size() < 4 || underscore == std::string::npos) continue;
    try {
      const std::size_t id = std::stoul(f[0].substr(underscore + 1));
      const std::string state = f[1].substr(0, f[1].find(' '));  // "CANCELLED by 0"
      tasks[id] = {{state, f[3]}, std::stoi(f[2].substr(0, f[2].find(':')))};
    } catch (const std::exception&) {
    }
  }
  return tasks;
}

/// One vemx experiment per OUT at a time: a second would submit the same trials again.
class FolderLock {
 public:
  explicit FolderLock(const fs::path& dir) {
    fs::create_directories(dir);
    const fs::path file = dir / "lock";
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error(file.string() + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error("another vemx experiment is following " + dir.parent_path().string() + " (" + file.string() + " is locked)");
    }
  }
  ~FolderLock() { ::close(fd_); }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

/// sbatch's options that vemx sets itself and a --sbatch-arg must not move.
void check_sbatch_args(const std::vector<std::string>& args) {
  for (const std::string& a : args)
    for (const char* own : {"--array", "-a", "--output", "-o", "--error", "-e", "--parsable", "--job-name", "-J", "--wrap"}) {
      const std::string o = own;
      const bool is_long = o.size() > 2;
      if (a == o || (is_long && a.rfind(o + "=", 0) == 0) || (!is_long && a.rfind(o, 0) == 0 && a.size() > 2))
        throw std::invalid_argument("--sbatch-arg: '" + a + "' sets " + o + ", which vemx sets itself (the array, its logs in OUT/slurm/logs)");
    }
}

/// Writes the K-th submission's trials and batch script and submits them as one array; returns its record.
JobRecord submit(const ExperimentPlan& plan, const SlurmOptions& options, const std::set<std::string>& wanted, std::size_t k) {
  const fs::path dir = plan.out / "slurm";
  fs::create_directories(logs_dir(dir));
  json tasks = json::array();
  std::vector<std::string> trials;  // by array task id, in plan order
  for (const auto& condition : plan.conditions)
    for (std::uint64_t seed : plan.seeds)
      if (const std::string name = trial_name(condition, seed); wanted.count(name)) {
        tasks.push_back({{"trial", name}, {"condition", condition}, {"seed", seed}, {"dir", fs::absolute(trial_dir(plan, name)).string()}});
        trials.push_back(name);
      }
  const std::string stem = "submission-" + std::to_string(k);
  const json submission = {{"world", plan.world}, {"minutes", plan.minutes}, {"options", plan.options}, {"tasks", tasks}};
  write_file_atomically(dir / (stem + ".json"), submission.dump(2) + "\n");
  const std::string script = "#!/bin/sh\n# vemx experiment --backend slurm: array task I runs trial I of " + stem +
                             ".json and writes its report into the experiment's trials/ folder.\nexec " + quoted_for_sh(options.runner.string()) +
                             " slurm-task --plan " + quoted_for_sh(fs::absolute(dir / (stem + ".json")).string()) +
                             " --index \"$SLURM_ARRAY_TASK_ID\"\n";
  write_file_atomically(dir / (stem + ".sh"), script);
  fs::permissions(dir / (stem + ".sh"),
                  fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);

  std::vector<std::string> argv = {
      "sbatch", "--parsable", "--job-name=vemx-experiment",
      "--array=0-" + std::to_string(trials.size() - 1) + (options.array_limit > 0 ? "%" + std::to_string(options.array_limit) : ""),
      "--output=" + (fs::absolute(logs_dir(dir)) / log_name("%A", "%a")).string()};
  if (!options.partition.empty()) argv.push_back("--partition=" + options.partition);
  argv.insert(argv.end(), options.sbatch_args.begin(), options.sbatch_args.end());
  argv.push_back(fs::absolute(dir / (stem + ".sh")).string());
  const CommandResult r = run_command(argv);
  if (r.exit_code != 0) throw std::runtime_error("sbatch refused the job array (exit " + std::to_string(r.exit_code) + "): " + trimmed(r.err));
  const std::string id_text = trimmed(r.out.substr(0, r.out.find(';')));  // "JOBID" or "JOBID;CLUSTER"
  JobRecord job;
  try {
    job.job_id = std::stoull(id_text);
  } catch (const std::exception&) {
    throw std::runtime_error("sbatch --parsable printed '" + trimmed(r.out) + "', not a job id");
  }
  job.submission = "slurm/" + stem + ".json";
  job.trials = trials;
  return job;
}

std::string describe(const std::vector<FailedTask>& tasks) {
  std::string text = std::to_string(tasks.size()) + " Slurm task(s) ended without a report (run the same command again to resubmit them):";
  for (const auto& t : tasks) {
    text += "\n  " + t.trial + ": job " + std::to_string(t.job_id) + " task " + std::to_string(t.task_id);
    if (!t.node.empty()) text += " on " + t.node;
    text += ", " + t.state;
    if (t.exit_code) text += ", exit " + std::to_string(*t.exit_code);
    text += "; log " + t.log.string() + (fs::exists(t.log) ? "" : " (not written: the task never started)");
  }
  return text;
}

}  // namespace

SlurmTasksFailed::SlurmTasksFailed(std::vector<FailedTask> tasks) : std::runtime_error(describe(tasks)), tasks_(std::move(tasks)) {}

SlurmRun run_on_slurm(const ExperimentPlan& plan, const SlurmOptions& options, const std::function<void(const Progress&)>& progress,
                      const std::function<bool()>& interrupted) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  check_sbatch_args(options.sbatch_args);
  if (!plan.memory.empty())
    throw std::invalid_argument("--memory: a server memory needs the server backend (Slurm tasks run vemx-explore, which has none)");
  write_plan(plan);
  const FolderLock lock(plan.out / "slurm");
  std::vector<JobRecord> jobs = read_jobs(plan);

  // Trials of earlier jobs still queued or running are followed, not submitted again.
  std::set<std::string> in_flight;
  std::vector<std::size_t> followed;  // indices into jobs
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    if (jobs[j].ended) continue;
    const auto tasks = query_tasks(jobs[j].job_id);
    bool active = false;
    if (tasks)
      for (const auto& [id, t] : *tasks) {
        if (is_terminal(t.state)) continue;
        active = true;
        if (id == kUnsplitTasks)  // which of them the range holds, squeue does not say: all that lack a report
          in_flight.insert(jobs[j].trials.begin(), jobs[j].trials.end());
        else if (id < jobs[j].trials.size())
          in_flight.insert(jobs[j].trials[id]);
      }
    if (active)
      followed.push_back(j);
    else
      jobs[j].ended = true;
  }
  std::set<std::string> missing;
  for (const std::string& name : collect_reports(plan).missing)
    if (!in_flight.count(name)) missing.insert(name);
  if (!missing.empty()) {
    std::size_t k = 1;
    while (fs::exists(plan.out / "slurm" / ("submission-" + std::to_string(k) + ".json"))) ++k;
    jobs.push_back(submit(plan, options, missing, k));
    followed.push_back(jobs.size() - 1);
  }
  write_jobs(plan, jobs);

  SlurmRun run;
  for (std::size_t j : followed) run.job_ids.push_back(jobs[j].job_id);
  const std::size_t total = plan.conditions.size() * plan.seeds.size();
  std::map<std::pair<std::size_t, std::size_t>, TaskState> last_seen;  // (job, task) -> squeue's last word
  std::vector<std::size_t> active = followed;
  int squeue_failures = 0;  // in a row: a busy slurmctld times out now and then
  while (true) {
    for (auto it = active.begin(); it != active.end();) {
      std::optional<std::map<std::size_t, TaskState>> tasks;
      try {
        tasks = query_tasks(jobs[*it].job_id);
        squeue_failures = 0;
      } catch (const std::runtime_error& e) {
        if (++squeue_failures >= kSqueueAttempts) throw;
        std::fprintf(stderr, "vemx: %s (trying again)\n", e.what());
        ++it;
        continue;
      }
      bool still = false;
      if (tasks)
        for (const auto& [id, t] : *tasks) {
          last_seen[{*it, id}] = t;
          still |= !is_terminal(t.state);
        }
      if (still) {
        ++it;
      } else {
        jobs[*it].ended = true;
        it = active.erase(it);
      }
    }
    Progress p{0, total, {}, std::chrono::duration<double>(Clock::now() - start).count()};
    for (const auto& condition : plan.conditions)
      for (std::uint64_t seed : plan.seeds) p.done += has_report(plan, trial_name(condition, seed));
    for (std::size_t j : active)
      for (std::size_t id = 0; id < jobs[j].trials.size(); ++id)
        if (const auto s = last_seen.find({j, id}); s != last_seen.end() && s->second.state == "RUNNING")
          p.running.push_back(jobs[j].trials[id] + " (task " + std::to_string(jobs[j].job_id) + "_" + std::to_string(id) + " on " + s->second.node +
                              ")");
    progress(p);
    if (active.empty()) break;
    if (interrupted()) {
      run.detached = true;
      break;
    }
    const auto until = Clock::now() + std::chrono::duration<double>(options.poll_s);
    while (Clock::now() < until && !interrupted()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  write_jobs(plan, jobs);
  Collected collected = collect_reports(plan);
  // Shared storage may show a node's report some seconds late (NFS attribute caches): give the missing ones
  // a few polls before calling their tasks failed.
  for (int grace = 0; !run.detached && !collected.missing.empty() && grace < kReportGracePolls && !interrupted(); ++grace) {
    std::this_thread::sleep_for(std::chrono::duration<double>(options.poll_s));
    collected = collect_reports(plan);
  }
  run.results = std::move(collected.results);
  if (run.detached) return run;

  std::vector<FailedTask> failed;
  for (std::size_t j : followed) {
    const auto accounted = account_tasks(jobs[j].job_id);
    for (std::size_t id = 0; id < jobs[j].trials.size(); ++id) {
      const std::string& name = jobs[j].trials[id];
      if (std::find(collected.missing.begin(), collected.missing.end(), name) == collected.missing.end()) continue;
      FailedTask t{name, jobs[j].job_id, id, "unknown", "", std::nullopt, task_log(plan.out / "slurm", jobs[j].job_id, id)};
      if (const auto s = last_seen.find({j, id}); s != last_seen.end()) t.state = s->second.state, t.node = s->second.node;
      if (const auto a = accounted.find(id); a != accounted.end())
        t.state = a->second.first.state, t.node = a->second.first.node, t.exit_code = a->second.second;
      const json placement = read_json(trial_dir(plan, name) / "placement.json");
      if (placement.is_object() && placement.value("slurm_job_id", std::uint64_t(0)) == jobs[j].job_id && placement.contains("exit_code") &&
          placement.at("exit_code").is_number_integer())
        t.exit_code = placement.at("exit_code").get<int>();
      failed.push_back(std::move(t));
    }
  }
  if (!failed.empty()) throw SlurmTasksFailed(std::move(failed));
  return run;
}

namespace {

volatile std::sig_atomic_t g_trial_pid = 0;
extern "C" void pass_on_sigterm(int) {
  if (g_trial_pid > 0) ::kill(pid_t(g_trial_pid), SIGTERM);
}

}  // namespace

int run_slurm_task(const fs::path& submission, std::size_t index, const fs::path& explore) {
  const json doc = read_json(submission);
  if (!doc.is_object()) throw std::invalid_argument(submission.string() + ": cannot be read as JSON");
  json task;
  std::vector<std::string> argv;
  fs::path dir;
  try {
    const json& tasks = doc.at("tasks");
    if (index >= tasks.size())
      throw std::invalid_argument(submission.string() + ": --index " + std::to_string(index) + " is past its " + std::to_string(tasks.size()) +
                                  " tasks");
    task = tasks.at(index);
    dir = task.at("dir").get<std::string>();
    std::ostringstream minutes;
    minutes.precision(17);
    minutes << doc.at("minutes").get<double>();
    argv = {explore.string(),
            "--world",
            doc.at("world").get<std::string>(),
            "--condition",
            task.at("condition").get<std::string>(),
            "--seed",
            std::to_string(task.at("seed").get<std::uint64_t>()),
            "--minutes",
            minutes.str(),
            "--out",
            dir.string()};
    for (const auto& [name, value] : doc.at("options").items()) argv.insert(argv.end(), {"--set", name + "=" + value.get<std::string>()});
  } catch (const json::exception& e) {
    throw std::invalid_argument(submission.string() + ": " + e.what());
  }
  auto env = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(v ? v : "");
  };
  auto env_number = [&](const char* name) -> json {
    try {
      return env(name).empty() ? json(nullptr) : json(std::stoull(env(name)));
    } catch (const std::exception&) {
      return nullptr;
    }
  };
  std::string node = env("SLURMD_NODENAME");
  if (node.empty()) {
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    node = host;
  }
  json placement = {{"backend", "slurm"},
                    {"node", node},
                    {"slurm_job_id", env_number("SLURM_ARRAY_JOB_ID")},
                    {"slurm_array_task_id", env_number("SLURM_ARRAY_TASK_ID")},
                    {"submission", submission.string()},
                    {"started_utc", utc_now()}};
  if (placement.at("slurm_job_id").is_number() && placement.at("slurm_array_task_id").is_number())
    placement["log"] =
        task_log(submission.parent_path(), placement.at("slurm_job_id").get<std::uint64_t>(), placement.at("slurm_array_task_id").get<std::size_t>())
            .string();
  std::printf("vemx slurm-task: %s on %s\n", task.at("trial").get<std::string>().c_str(), node.c_str());
  std::fflush(stdout);
  fs::create_directories(dir);
  fs::remove(dir / "map_snapshot.pb");  // a map an earlier server run streamed is not this trial's (Figure 6)
  write_file_atomically(dir / "placement.json", placement.dump(2) + "\n");

  std::signal(SIGTERM, pass_on_sigterm);
  int spawned = 0;
  const pid_t pid = spawn(argv, nullptr, spawned);
  if (spawned != 0) throw std::runtime_error(argv[0] + ": cannot be run (" + std::strerror(spawned) + ")");
  g_trial_pid = pid;
  int code = wait_for_exit(pid);
  g_trial_pid = 0;
  if (code == 0 && !fs::exists(dir / "report.json")) {
    std::fprintf(stderr, "vemx slurm-task: %s exited 0 but wrote no %s\n", argv[0].c_str(), (dir / "report.json").c_str());
    code = 1;
  }
  placement["exit_code"] = code;
  placement["ended_utc"] = utc_now();
  write_file_atomically(dir / "placement.json", placement.dump(2) + "\n");
  return code;
}

}  // namespace vemx::experiment
