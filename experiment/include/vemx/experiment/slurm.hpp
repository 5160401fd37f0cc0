#pragma once
// The experiment as a Slurm job array: the trials without a report go into one sbatch array, each task runs
// one of them with vemx-explore on whichever node Slurm picks and writes its report into OUT (which every node
// must see at the same path: shared storage), and the submitting command follows the tasks with squeue until
// they end. Slurm is driven through its commands (sbatch, squeue, sacct), as a researcher would.
//
// OUT/slurm/ holds what the backend keeps between runs: submission-K.json (the trials of the K-th submission,
// one per array index, everything a task needs), submission-K.sh (the batch script), jobs.json (each job
// submitted for OUT and its trials) and logs/JOB_TASK.log (each task's output).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vemx/experiment/experiment.hpp"

namespace vemx::experiment {

struct SlurmOptions {
  std::string partition;                 ///< sbatch --partition; empty: the cluster's default
  int array_limit = 0;                   ///< at most this many tasks at once (--array=0-N%LIMIT); 0: Slurm's limits only
  std::vector<std::string> sbatch_args;  ///< passed to sbatch as given, after vemx's own (--time=30, --mem=4G, --container=...)
  std::filesystem::path runner;          ///< the vemx binary each task runs as `vemx slurm-task`, by a path every node has
  double poll_s = 2.0;                   ///< how often squeue is asked while following
};

/// A trial whose Slurm task ended without a report.
struct FailedTask {
  std::string trial;  ///< CONDITION-seedS
  std::uint64_t job_id = 0;
  std::size_t task_id = 0;
  std::string state;             ///< Slurm's last word on it (FAILED, CANCELLED, TIMEOUT, NODE_FAIL, ...); "unknown" once Slurm forgot the job
  std::string node;              ///< where it ran; empty when that cannot be told
  std::optional<int> exit_code;  ///< the trial's exit status, where the task lived to record it
  std::filesystem::path log;     ///< OUT/slurm/logs/JOB_TASK.log
};

/// Thrown by run_on_slurm once every task has ended and some left no report; what() names each of them.
class SlurmTasksFailed : public std::runtime_error {
 public:
  explicit SlurmTasksFailed(std::vector<FailedTask> tasks);
  const std::vector<FailedTask>& tasks() const { return tasks_; }

 private:
  std::vector<FailedTask> tasks_;
};

struct SlurmRun {
  std::vector<TrialResult> results;    ///< every trial with a report, earlier runs' included, in plan order
  std::vector<std::uint64_t> job_ids;  ///< the jobs this run submitted or followed
  bool detached = false;               ///< interrupted: the jobs go on without us
};

/// Writes OUT/plan.json, follows any job an earlier run submitted for OUT that is still queued or running,
/// then submits one job array of the trials still without a report (none when all have one) and follows it,
/// reporting progress (done: reports in OUT; running: squeue's RUNNING tasks) every poll. Returns once every
/// task has ended, or at once when `interrupted` returns true (the jobs keep running: a rerun follows them).
/// Throws SlurmTasksFailed when tasks ended without a report (a rerun resubmits exactly those), and
/// std::runtime_error naming the command when sbatch cannot be run or refuses, or squeue fails five polls in a
/// row (the jobs go on; a rerun follows them).
SlurmRun run_on_slurm(const ExperimentPlan& plan, const SlurmOptions& options, const std::function<void(const Progress&)>& progress,
                      const std::function<bool()>& interrupted);

/// What one array task does (`vemx slurm-task --plan SUBMISSION --index I`): reads trial I of the submission,
/// records where it runs in the trial's placement.json (node, job and task id, log), runs `explore` (the
/// vemx-explore binary) on it with the submission's world, minutes and settings, writing the report into
/// the trial's folder, and records the exit code. Returns the exit code the task should end with (the
/// trial's). SIGTERM (scancel, a time limit) is passed on to the trial. Throws std::invalid_argument naming
/// the file or the field when the submission cannot be read, std::runtime_error when the trial cannot start.
int run_slurm_task(const std::filesystem::path& submission, std::size_t index, const std::filesystem::path& explore);

}  // namespace vemx::experiment
