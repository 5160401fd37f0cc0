#!/usr/bin/env bash
# vemx experiment end to end on a server of its own: 2 conditions x 2 trials x 2 minutes write the summary,
# the figures and every report; a second run resumes (nothing to do); bad input is refused; an interrupted
# experiment keeps what it finished and says how to resume.
set -u
vemx="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/../support/expect.sh"

expect small 0 "| lstm-inference | 2 |" -- "$vemx" experiment --conditions frontier,lstm-inference --trials 2 --minutes 2 \
  --set memory.score_every_ticks=5 --out "$work/e"
for f in summary.md summary.json rooms.png ssim_by_kind.png ssim_by_kind.csv ssim_trace.png ssim_map.png \
         trials/frontier-seed1/report.json trials/frontier-seed2/report.json trials/lstm-inference-seed1/report.json trials/lstm-inference-seed2/map.png; do
  [ -s "$work/e/$f" ] || fail "missing $f"
done
echo "ok   every file"
/usr/bin/python3 - "$work/e" <<'PY' && echo "ok   summary.json" || fail "summary.json"
import json, sys, os
s = json.load(open(os.path.join(sys.argv[1], "summary.json")))
c = {x["condition"]: x for x in s["conditions"]}
assert set(c) == {"frontier", "lstm-inference"} and s["seeds"] == [1, 2], s
for name, x in c.items():
    reports = [json.load(open(os.path.join(sys.argv[1], "trials", f"{name}-seed{k}", "report.json"))) for k in (1, 2)]
    assert x["anomaly_rooms"] == sum(r["summary"]["anomaly_rooms_explored"] for r in reports), (name, x)
    assert x["anomaly_rooms"] + x["plain_rooms"] == sum(r["summary"]["rooms_explored"] for r in reports), (name, x)
    assert all(r["summary"]["seed"] in (1, 2) and r["summary"]["condition"] == name for r in reports)
    assert abs(x["coverage_m2_mean"] - sum(r["summary"]["coverage_m2"] for r in reports) / 2) < 1e-9, (name, x)
    kinds = {}
    for r in reports:
        for room in r["rooms"]:
            kinds[room["kind"]] = kinds.get(room["kind"], 0.0) + room["time_inside_s"] / 2
    assert x["time_in_rooms_by_kind_s"].keys() == kinds.keys() and all(abs(x["time_in_rooms_by_kind_s"][k] - v) < 1e-9 for k, v in kinds.items()), (name, x)
    assert x["forgetting"] is None and all(r["forgetting"] == [] for r in reports), "only lstm-learning measures forgetting"
# Same seeds, same start poses in every condition.
starts = {name: [json.load(open(os.path.join(sys.argv[1], "trials", f"{name}-seed{k}", "report.json")))["summary"]["start_pose"] for k in (1, 2)] for name in c}
assert starts["frontier"] == starts["lstm-inference"], starts
assert c["frontier"]["p_vs_frontier"] is None and "p_vs_frontier" in c["lstm-inference"]
PY
head -2 "$work/e/ssim_by_kind.csv" | grep -q "condition,kind,samples,mean,std" && echo "ok   ssim_by_kind.csv" || fail "ssim_by_kind.csv"
cp "$work/e/summary.json" "$work/first.json"
expect resume 0 "4 reports" -- "$vemx" experiment --conditions frontier,lstm-inference --trials 2 --minutes 2 --set memory.score_every_ticks=5 --out "$work/e"
/usr/bin/python3 -c "import json,sys; a,b=(json.load(open(f)) for f in sys.argv[1:]); [x.pop('wall_time_s') for s in (a,b) for x in s['conditions']]; assert a==b" \
  "$work/first.json" "$work/e/summary.json" && echo "ok   a resumed experiment reuses its reports" || fail "resume changed the summary"

expect unknown-condition 2 "unknown condition 'telepathy'" -- "$vemx" experiment --conditions frontier,telepathy --out "$work/x"
expect empty-seeds 2 "empty range" -- "$vemx" experiment --seeds 5-3 --out "$work/x"
expect zero-trials 2 "trials: must be at least 1" -- "$vemx" experiment --trials 0 --out "$work/x"
expect server-refuses 1 "NOT_FOUND" -- "$vemx" experiment --conditions frontier --trials 1 --world atlantis --out "$work/x"
expect no-server 3 "cannot connect" -- "$vemx" experiment --server 127.0.0.1:1 --conditions frontier --trials 1 --out "$work/x"

# Interrupted midway: the finished reports stay, and it says how to resume.
"$vemx" experiment --conditions frontier --trials 4 --minutes 4 --parallel 1 --out "$work/i" >"$work/i.log" 2>&1 &
pid=$!
for _ in $(seq 400); do
  [ -s "$work/i/trials/frontier-seed1/report.json" ] && break
  sleep 0.05
done
kill -INT "$pid"
wait "$pid"
rc=$?
[ "$rc" -eq 1 ] && grep -q "run the same command again to resume" "$work/i.log" && echo "ok   interrupted: says how to resume" || { fail "interrupt: exit $rc"; cat "$work/i.log"; }
[ -s "$work/i/trials/frontier-seed1/report.json" ] && [ ! -e "$work/i/trials/frontier-seed4/report.json" ] && echo "ok   interrupted: finished reports kept" || fail "interrupt: reports"
expect resume-interrupted 0 "| frontier | 4 |" -- "$vemx" experiment --conditions frontier --trials 4 --minutes 4 --parallel 1 --out "$work/i"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
