#!/usr/bin/env bash
# vemx, the command line, against a vemx-server on loopback:
#  - every executable has --version, and vemx-server logs it at start;
#  - --seed (and slurm-task --index) refuse what CLI11 would wrap or saturate to 18446744073709551615;
#  - a settings typo is a usage error (exit 2) from `vemx trial start` and `vemx experiment` (either backend),
#    before any progress bar;
#  - why a trial failed is shown by the watch, `vemx report` and `vemx trial list`;
#  - a watch and an experiment whose server is killed (kill -9) end with exit 3 within seconds;
#  - an experiment resumed with other settings is refused, naming each; with the same ones it resumes;
#  - --collect on a partial folder leaves no figure whose data it has not, and Figures 6 and 7 show one trial.
set -u
vemx="$1"
server_bin="$2"
shift 2
tools=("$@")  # the other executables, for --version
server_exit_signal=KILL  # a server still running at exit is killed, not stopped
. "$(dirname "$0")/../support/cli_test_lib.sh"
# Waits for the child PID to exit, 10 s at most: rc is its exit code, or empty while it still runs.
wait_up_to_10s() {
  rc=""
  for _ in $(seq 100); do
    if ! kill -0 "$1" 2>/dev/null; then
      wait "$1"
      rc=$?
      return
    fi
    sleep 0.1
  done
}
# kill_server_under NAME PID ERR PATTERN: kills the server (SIGKILL) under PID, a client of it, which must then
# exit 3 within 10 s with PATTERN in its stderr, the file ERR.
kill_server_under() {
  local name=$1 pid=$2 err=$3 pattern=$4
  kill -KILL "$server_pid"
  wait "$server_pid" 2>/dev/null
  server_pid=""
  wait_up_to_10s "$pid"
  if [ -z "$rc" ]; then
    kill -KILL "$pid"
    fail "$name: still running 10 s after its server was killed"
  elif [ "$rc" -eq 3 ] && grep -q "$pattern" "$err"; then
    echo "ok   $name: exit 3 once its server is killed ($(cat "$err"))"
  else
    fail "$name: exit $rc, $(cat "$err")"
  fi
}
version=$(sed -n 's/^project(vemx VERSION \([0-9.]*\).*/\1/p' "$(dirname "$0")/../../CMakeLists.txt")

# ---- --version ----
expect vemx-version 0 "^vemx $version\$" -- "$vemx" --version
expect server-version 0 "^vemx-server $version\$" -- "$server_bin" --version
for t in "${tools[@]}"; do
  expect "$(basename "$t")-version" 0 "^$(basename "$t") $version\$" -- "$t" --version
done

# ---- integers that would wrap ----
expect seed-negative 2 "--seed: '-1' is not an integer in \[0, 18446744073709551615\]" -- "$vemx" --server 127.0.0.1:1 trial start --seed -1
expect seed-huge 2 "--seed: '99999999999999999999' is not an integer in \[0, 18446744073709551615\]" -- \
  "$vemx" --server 127.0.0.1:1 trial start --seed 99999999999999999999
expect task-index-negative 2 "--index: '-1' is not an integer in \[0, 18446744073709551615\]" -- "$vemx" slurm-task --plan "$work/p.json" --index -1
expect seeds-negative 2 "--seeds: '-1' is not an integer in \[0, 18446744073709551615\]" -- "$vemx" experiment --seeds -1 --out "$work/x"
expect limit-negative 2 "--limit" -- "$vemx" --server 127.0.0.1:1 trial list --limit -1

# ---- a server: its version at start, a settings typo, a failed trial's reason ----
# The ros2 trial below has no robot: CycloneDDS on loopback only, on a domain no other test uses.
export CYCLONEDDS_URI='<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer Address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
domain=$((160 + $$ % 60))
start_server --robots sim,ros2
grep -q "vemx-server $version" "$work/server.log" && echo "ok   vemx-server logs its version at start" || fail "no version in the server's log"

# Said as the user wrote it: no wire code, no request's "options." before the name.
typo_refusal="vemx: --set exploration.frontier.gain_scal: no such trial setting; did you mean exploration.frontier.gain_scale? (vemx-server --print-config lists them all under trial:)"
expect trial-typo 2 "$typo_refusal" -- \
  "$vemx" --server "$addr" trial start --seed 1 --minutes 0.2 --set exploration.frontier.gain_scal=2
out=$("$vemx" --server "$addr" experiment --conditions frontier --seeds 1 --minutes 0.2 --set exploration.frontier.gain_scal=2 --out "$work/typo" 2>"$work/typo.err")
rc=$?
[ "$rc" -eq 2 ] && grep -qF "$typo_refusal" "$work/typo.err" && ! grep -q "options\.\|INVALID_ARGUMENT" "$work/typo.err" && [ -z "$out" ] &&
  echo "ok   experiment-typo: exit 2, before any progress bar" || fail "experiment-typo: exit $rc, stdout '$out', stderr $(cat "$work/typo.err")"
# The Slurm backend has no server to ask: vemx-explore, which its tasks run, is asked before anything is submitted.
expect slurm-typo 2 "vemx: vemx-explore, which each Slurm task runs, refuses this plan: --set exploration.frontier.gain_scal: no such trial setting" -- \
  "$vemx" experiment --backend slurm --conditions frontier --seeds 1 --minutes 0.2 --set exploration.frontier.gain_scal=2 --out "$work/slurm-typo"
[ ! -e "$work/slurm-typo/slurm" ] && echo "ok   slurm-typo: nothing submitted" || fail "slurm-typo: $work/slurm-typo/slurm was written"
expect minutes-refusal 2 "^vemx: --minutes: must be in (0, 1440\]$" -- "$vemx" --server "$addr" trial start --minutes 5000
expect not-a-setting-refusal 1 "the server refused: NOT_FOUND" -- "$vemx" --server "$addr" trial start --world atlantis --set tick_hz=10

expect failed-watch 1 "trial t000001: failed: robot: nothing heard on /scan" -- "$vemx" --server "$addr" trial start --robot ros2 --domain "$domain" \
  --minutes 1 --set robot.connect_timeout_s=0.5 --watch
expect failed-watch-again 1 "trial t000001: failed: robot: nothing heard on /scan" -- "$vemx" --server "$addr" trial watch t000001
expect failed-report 1 "the server refused: FAILED_PRECONDITION: get_report.trial_id: trial t000001 has no report (failed): robot: nothing heard on /scan" -- \
  "$vemx" --server "$addr" report t000001
expect failed-map 1 "has no report (failed): robot: nothing heard on /scan" -- "$vemx" --server "$addr" map t000001 --png "$work/m.png"
expect failed-list 0 "^          failed: robot: nothing heard on /scan" -- "$vemx" --server "$addr" trial list

# ---- the server killed under a watch and under an experiment: exit 3, in bounded time ----
started=$("$vemx" --server "$addr" --json trial start --seed 2 --minutes 600)
id=$(/usr/bin/python3 -c "import json,sys; print(json.loads(sys.argv[1])['trial_id'])" "$started")
"$vemx" --server "$addr" trial watch "$id" >"$work/watch.out" 2>"$work/watch.err" &
watch_pid=$!
sleep 1
kill_server_under watch "$watch_pid" "$work/watch.err" "^vemx: connection lost while watching trial $id: "

rm -rf "$work/data"
start_server
"$vemx" --server "$addr" experiment --conditions frontier --seeds 1 --minutes 600 --out "$work/killed" >"$work/ex.out" 2>"$work/ex.err" &
ex_pid=$!
for _ in $(seq 100); do
  "$vemx" --server "$addr" trial list 2>/dev/null | grep -q running && break
  sleep 0.1
done
kill_server_under experiment "$ex_pid" "$work/ex.err" "^vemx: connection lost: "

# ---- resuming with other settings ----
expect first-run 0 "| frontier | 2 |" -- "$vemx" experiment --conditions frontier,lstm-inference --seeds 1-2 --minutes 0.5 --out "$work/ex"
/usr/bin/python3 -c "import json,sys; m=json.load(open(sys.argv[1])); assert (m['condition'], m['seed']) == ('lstm-inference', 1), m" "$work/ex/ssim_map.json" &&
  echo "ok   first-run: Figure 6 of lstm-inference seed 1" || fail "first-run: ssim_map.json"
cp "$work/ex/summary.json" "$work/first.json"
"$vemx" experiment --conditions frontier,lstm-inference --seeds 1-2 --minutes 0.3 --set exploration.frontier.gain_scale=2 --out "$work/ex" \
  >"$work/changed.out" 2>"$work/changed.err"
rc=$?
cat >"$work/changed.want" <<WANT
vemx: --out: $work/ex holds trials run with other settings than these, and resuming would label their results with these:
  --minutes: 0.5 then, 0.3 now
  --set exploration.frontier.gain_scale: not set then, 2 now
Give another --out for a new experiment, or the earlier settings to resume this one.
Run with --help for usage.
WANT
[ "$rc" -eq 2 ] && cmp -s "$work/changed.want" "$work/changed.err" && [ ! -s "$work/changed.out" ] &&
  echo "ok   resume-changed: refused, naming each setting" || { fail "resume-changed: exit $rc:"; diff "$work/changed.want" "$work/changed.err"; }
cmp -s "$work/first.json" "$work/ex/summary.json" && grep -q '"minutes": 0.5' "$work/ex/plan.json" &&
  echo "ok   resume-changed: nothing rewritten" || fail "resume-changed rewrote the summary or the plan"
expect resume-same 0 "and 4 reports" -- "$vemx" experiment --conditions frontier,lstm-inference --seeds 1-2 --minutes 0.5 --out "$work/ex"
/usr/bin/python3 -c "import json,sys; a,b=(json.load(open(f)) for f in sys.argv[1:]); [x.pop('wall_time_s') for s in (a,b) for x in s['conditions']]; assert a==b" \
  "$work/first.json" "$work/ex/summary.json" && echo "ok   resume-same reuses the reports" || fail "resume-same changed the summary"

# ---- the figures come from this run's data only; Figures 6 and 7 show one trial ----
same_trial() {  # same_trial SEED: ssim_map.json and ssim_trace.csv are both of lstm-inference seed SEED
  /usr/bin/python3 - "$work/ex" "$1" <<'PY'
import csv, json, os, sys
out, seed = sys.argv[1], int(sys.argv[2])
meta = json.load(open(os.path.join(out, "ssim_map.json")))
trace = list(csv.DictReader(open(os.path.join(out, "ssim_trace.csv"))))
assert (meta["condition"], meta["seed"]) == ("lstm-inference", seed), meta
assert {(r["condition"], int(r["seed"])) for r in trace} == {("lstm-inference", seed)}, trace[0]
for f in ("ssim_map.png", "ssim_trace.png"):
    assert os.path.getmtime(os.path.join(out, f)) >= os.path.getmtime(os.path.join(out, "summary.json")), f + " is older than the summary"
PY
}
same_trial 1 && echo "ok   Figures 6 and 7: the same trial (first run, resumed)" || fail "Figures 6 and 7 differ after the resume"
rm "$work/ex/trials/lstm-inference-seed1/report.json"
expect collect-partial 0 "Partial: 1 of 4 trials" -- "$vemx" experiment --collect "$work/ex"
same_trial 2 && echo "ok   collect-partial: Figures 6 and 7 of a trial it has, none of the one missing" || fail "collect-partial: the figures of seed 1, missing"
rm "$work/ex/trials/lstm-inference-seed2/report.json"
expect collect-frontier-only 0 "Partial: 2 of 4 trials" -- "$vemx" experiment --collect "$work/ex"
for f in ssim_by_kind.png ssim_by_kind.csv ssim_trace.png ssim_trace.csv ssim_map.png; do
  [ -e "$work/ex/$f" ] && fail "--collect kept $f without a trial with SSIM"
done
[ -s "$work/ex/rooms.png" ] && echo "ok   collect-frontier-only: rooms.png, and no SSIM figure" || fail "no rooms.png"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
