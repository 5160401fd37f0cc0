#!/usr/bin/env bash
# vemx experiment --backend slurm on a one-node Slurm cluster the test starts itself (README: "Experiments on a
# Slurm cluster"): two conditions x 3 seeds x 2 minutes give the same rooms per trial as the same plan run on a
# server (the trials are deterministic); a task that fails is named with its job, task and log, --collect on the
# partial folder names the missing trial, and the rerun resubmits that trial alone; a follower interrupted with
# Ctrl-C leaves the job running and the rerun follows it instead of submitting again; squeue failing now and
# then is tried again. Exits 77 (skipped) where the cluster cannot start.
set -u
vemx="$1"
. "$(dirname "$0")/../support/cli_test_lib.sh"
chmod 755 "$work"  # munged, as user munge, must reach its socket inside
. "$(dirname "$0")/../support/slurm_cluster.sh"
at_exit() { stop_slurm_cluster; }

if ! start_slurm_cluster "$work/cluster"; then
  echo "SKIP: the one-node Slurm cluster could not start: $slurm_skip_reason"
  exit 77
fi
echo "ok   cluster: $(sinfo --noheader --format='%P %D node(s) %c CPUs %t')"

plan=(--conditions frontier,lstm-inference --seeds 1-3 --minutes 2)
expect server-backend 0 "| lstm-inference | 3 |" -- "$vemx" experiment "${plan[@]}" --out "$work/local"

# One trial cannot write its folder (a file is in its place), so its task fails; the others finish.
mkdir -p "$work/s/trials"
echo "in the way" >"$work/s/trials/lstm-inference-seed2"
out=$("$vemx" experiment --backend slurm "${plan[@]}" --array-limit 2 --out "$work/s" 2>&1)
rc=$?
job1=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))[0]["job_id"])' "$work/s/slurm/jobs.json" 2>/dev/null)
if [ "$rc" -eq 1 ] && grep -q "1 Slurm task(s) ended without a report" <<<"$out" &&
   grep -q "lstm-inference-seed2: job $job1 task 4 on localhost, FAILED; log $work/s/slurm/logs/${job1}_4.log" <<<"$out" &&
   grep -q "lstm-inference-seed2" "$work/s/slurm/logs/${job1}_4.log"; then
  echo "ok   a failed task: named with its job, task, node and log"
else
  fail "failed task: exit $rc, output:"; echo "$out" | sed 's/^/    /'
fi
n=$(ls "$work"/s/trials/*/report.json 2>/dev/null | wc -l)
[ "$n" -eq 5 ] && echo "ok   the other five trials have their reports" || fail "$n reports after the failed run"

expect collect-partial 0 "1 of 6 trials have no report yet.*lstm-inference-seed2" -- "$vemx" experiment --collect "$work/s"
/usr/bin/python3 - "$work/s/summary.json" <<'PY' && echo "ok   collect: the summary lists the missing trial" || fail "collect summary"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["missing"] == ["lstm-inference-seed2"], s["missing"]
assert [(t["condition"], t["seed"]) for t in s["trials"]] == [("frontier", 1), ("frontier", 2), ("frontier", 3), ("lstm-inference", 1), ("lstm-inference", 3)], s["trials"]
assert {c["condition"]: c["trials"] for c in s["conditions"]} == {"frontier": 3, "lstm-inference": 2}
PY

rm "$work/s/trials/lstm-inference-seed2"
expect rerun 0 "| lstm-inference | 3 |" -- "$vemx" experiment --backend slurm "${plan[@]}" --array-limit 2 --out "$work/s"
/usr/bin/python3 - "$work/s" "$work/local" <<'PY' && echo "ok   the rerun resubmitted the failed trial alone; every trial's rooms equal the server's" || fail "rerun or rooms"
import json, os, sys
s_dir, local_dir = sys.argv[1:]
jobs = json.load(open(os.path.join(s_dir, "slurm", "jobs.json")))
assert len(jobs) == 2 and jobs[1]["trials"] == ["lstm-inference-seed2"] and len(jobs[0]["trials"]) == 6, jobs
assert len(json.load(open(os.path.join(s_dir, "slurm", "submission-2.json")))["tasks"]) == 1
summary = json.load(open(os.path.join(s_dir, "summary.json")))
assert summary["backend"] == "slurm" and summary["missing"] == [], summary
assert summary["slurm_job_ids"] == [jobs[0]["job_id"], jobs[1]["job_id"]], summary["slurm_job_ids"]
local = json.load(open(os.path.join(local_dir, "summary.json")))
assert local["backend"] == "server" and local["slurm_job_ids"] == [] and all(t["node"] is None for t in local["trials"]), local["trials"]
for t in summary["trials"]:
    name = f'{t["condition"]}-seed{t["seed"]}'
    job, task = (jobs[1]["job_id"], 0) if name == "lstm-inference-seed2" else (jobs[0]["job_id"], jobs[0]["trials"].index(name))
    assert (t["node"], t["slurm_job_id"], t["slurm_array_task_id"]) == ("localhost", job, task), t
    a, b = (json.load(open(os.path.join(d, "trials", name, "report.json"))) for d in (s_dir, local_dir))
    rooms = lambda r: [(x["id"], x["explored"], x["anomalous"], x["time_inside_s"]) for x in r["rooms"]]
    assert rooms(a) == rooms(b), (name, rooms(a), rooms(b))
    assert a["summary"]["coverage_m2"] == b["summary"]["coverage_m2"] and a["summary"]["model_id"] == b["summary"]["model_id"], name
    assert a["settings"] == b["settings"], name
for key in ("anomaly_rooms", "plain_rooms", "first_room_anomalous"):
    assert [c[key] for c in summary["conditions"]] == [c[key] for c in local["conditions"]], key
PY
expect nothing-left 0 "| frontier | 3 |" -- "$vemx" experiment --backend slurm "${plan[@]}" --out "$work/s"
/usr/bin/python3 -c 'import json,sys; assert len(json.load(open(sys.argv[1]))) == 2' "$work/s/slurm/jobs.json" &&
  echo "ok   a complete experiment submits nothing" || fail "a complete experiment submitted a job"

# Ctrl-C stops following, not the job; the same command again follows that job rather than submitting anew.
interrupt_when "$work/d/slurm/jobs.json" 10 "$work/d.log" \
  "$vemx" experiment --backend slurm --conditions lstm-inference --seeds 4-5 --minutes 2 --out "$work/d"
[ "$rc" -eq 1 ] && grep -q "goes on running on the cluster" "$work/d.log" && echo "ok   interrupted: the job goes on" || { fail "detach: exit $rc"; cat "$work/d.log"; }
expect follow-earlier-job 0 "| lstm-inference | 2 |" -- "$vemx" experiment --backend slurm --conditions lstm-inference --seeds 4-5 --minutes 2 --out "$work/d"
/usr/bin/python3 -c 'import json,sys; assert len(json.load(open(sys.argv[1]))) == 1' "$work/d/slurm/jobs.json" &&
  echo "ok   the rerun followed the running job" || fail "the rerun submitted again: $(cat "$work/d/slurm/jobs.json")"

# A busy slurmctld times squeue out now and then: a failed poll is tried again; five in a row end the follow.
mkdir -p "$work/flaky" "$work/down"
cat >"$work/flaky/squeue" <<EOF
#!/bin/sh
n=\$(cat "$work/flaky/count" 2>/dev/null || echo 0)
echo \$((n + 1)) >"$work/flaky/count"
if [ \$((n % 2)) -eq 1 ]; then echo "squeue: error: slurm_load_jobs error: Socket timed out on send/recv operation" >&2; exit 1; fi
exec "$(command -v squeue)" "\$@"
EOF
printf '#!/bin/sh\necho "squeue: error: slurm_load_jobs error: Unable to contact slurm controller" >&2\nexit 1\n' >"$work/down/squeue"
chmod +x "$work/flaky/squeue" "$work/down/squeue"
expect squeue-flaky 0 "Socket timed out on send/recv operation (trying again)" -- env PATH="$work/flaky:$PATH" \
  "$vemx" experiment --backend slurm --conditions frontier --seeds 1-2 --minutes 1 --out "$work/q1"
expect squeue-down 1 "squeue --jobs=[0-9]* failed (exit 1): squeue: error: slurm_load_jobs error: Unable to contact slurm controller" -- \
  env PATH="$work/down:$PATH" "$vemx" experiment --backend slurm --conditions frontier --seeds 1 --minutes 1 --out "$work/q2"

expect memory-refused 2 "memory: a server memory needs the server backend" -- "$vemx" experiment --backend slurm --conditions lstm-learning --memory home --out "$work/x"
expect array-is-ours 2 "sbatch-arg: '--array=0-3' sets --array" -- "$vemx" experiment --backend slurm --sbatch-arg=--array=0-3 --out "$work/x"
expect unknown-backend 2 "backend: 'pbs' is not server or slurm" -- "$vemx" experiment --backend pbs --out "$work/x"
expect server-and-slurm 2 "server: the slurm backend" -- "$vemx" --server 127.0.0.1:1 experiment --backend slurm --out "$work/x"
expect bad-partition 1 "sbatch refused the job array" -- "$vemx" experiment --backend slurm --conditions frontier --trials 1 --partition atlantis --out "$work/x"
expect collect-nothing 2 "collect: .*plan.json: cannot be read" -- "$vemx" experiment --collect "$work/nowhere"
expect collect-alone 2 "collect: the plan comes from DIR/plan.json; give --collect alone, without --seeds" -- "$vemx" experiment --collect "$work/s" --seeds 1-2

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
