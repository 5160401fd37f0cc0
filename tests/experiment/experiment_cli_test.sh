#!/usr/bin/env bash
# vemx experiment end to end on a server of its own: 2 conditions x 2 trials x 2 minutes write the summary,
# the figures and every report; a second run resumes (nothing to do); bad input is refused; an interrupted
# experiment keeps what it finished and says how to resume. The summary records every effective setting
# (the server's defaults, as --print-config lists them, and the override) and each checkpoint's sha256 and
# the curiosity threshold its trials used, the one in the checkpoint's manifest.
set -u
vemx="$1"
server="$2"
shipped_convlstm="$3"
. "$(dirname "$0")/../support/cli_test_lib.sh"

expect small 0 "| lstm-inference | 2 |" -- "$vemx" experiment --conditions frontier,lstm-inference --trials 2 --minutes 2 \
  --set memory.score_every_ticks=5 --out "$work/e"
for f in summary.md summary.json rooms.png rooms.pdf rooms.csv ssim_by_kind.png ssim_by_kind.pdf ssim_by_kind.csv ssim_trace.png ssim_trace.pdf ssim_trace.csv ssim_map.png ssim_map.pdf ssim_map.csv \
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
"$server" --print-config >"$work/config.yaml"
/usr/bin/python3 - "$work/e" "$work/config.yaml" "$shipped_convlstm" <<'PY' && echo "ok   summary: every effective setting and the checkpoint's sha256" || fail "summary settings"
import hashlib, json, os, sys, yaml
s = json.load(open(os.path.join(sys.argv[1], "summary.json")))
trial_defaults = yaml.safe_load(open(sys.argv[2]))["trial"]
def flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict): yield from flatten(v, prefix + k + ".")
        else: yield prefix + k, v
defaults = dict(flatten(trial_defaults))
defaults.pop("minutes")  # the trial length, a StartTrial field rather than a setting
assert s["options"] == {"memory.score_every_ticks": "5"}, s["options"]
# The checkpoint's own threshold (its manifest's) for lstm-inference; the frontier condition, which has no
# model, keeps curiosity.ssim_threshold's default: the one setting that differs between the trials.
threshold = json.load(open(sys.argv[3] + ".json"))["novelty_threshold"]["ssim"]
c = {x["condition"]: x for x in s["conditions"]}
assert [float(t) for t in c["lstm-inference"]["ssim_thresholds"]] == [threshold], (c["lstm-inference"]["ssim_thresholds"], threshold)
assert c["frontier"]["ssim_thresholds"] == []
differing = s["settings_differing"]
assert list(differing) == ["curiosity.ssim_threshold"] and sorted(float(v) for v in differing["curiosity.ssim_threshold"]) == sorted([threshold, 0.92]), differing
assert set(s["settings"]) | set(differing) == set(defaults), (set(s["settings"]) | set(differing)) ^ set(defaults)
assert s["settings"]["memory.score_every_ticks"] == "5", "the override"
assert s["settings"]["memory.checkpoint_threshold"] == "true"
for name, value in defaults.items():
    if name in ("memory.score_every_ticks", "curiosity.ssim_threshold"): continue
    text = ("true" if value else "false") if isinstance(value, bool) else str(value)
    assert s["settings"][name] == text or float(s["settings"][name]) == float(value), (name, s["settings"][name], value)
assert s["settings"]["curiosity.paper_gain"] == "300", "the tuned defaults"
sha = hashlib.sha256(open(sys.argv[3], "rb").read()).hexdigest()
assert c["lstm-inference"]["model_ids"] == [sha], (c["lstm-inference"]["model_ids"], sha)
assert c["frontier"]["model_ids"] == []
md = open(os.path.join(sys.argv[1], "summary.md")).read()
assert sha in md and f" | {c['lstm-inference']['ssim_thresholds'][0]} |" in md and "`memory.score_every_ticks=5`" in md, md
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
interrupt_when "$work/i/trials/frontier-seed1/report.json" 20 "$work/i.log" \
  "$vemx" experiment --conditions frontier --trials 4 --minutes 4 --parallel 1 --out "$work/i"
[ "$rc" -eq 1 ] && grep -q "run the same command again to resume" "$work/i.log" && echo "ok   interrupted: says how to resume" || { fail "interrupt: exit $rc"; cat "$work/i.log"; }
[ -s "$work/i/trials/frontier-seed1/report.json" ] && [ ! -e "$work/i/trials/frontier-seed4/report.json" ] && echo "ok   interrupted: finished reports kept" || fail "interrupt: reports"
expect resume-interrupted 0 "| frontier | 4 |" -- "$vemx" experiment --conditions frontier --trials 4 --minutes 4 --parallel 1 --out "$work/i"

# A robot's days: --memory runs the lstm-learning trials one after another on one shared memory, each from
# the version the one before it committed last, and plots the held-out SSIM per version.
expect memory-days 0 "## Memory \`home\`" -- "$vemx" experiment --conditions lstm-learning --seeds 1-3 --minutes 0.5 --parallel 2 --memory home \
  --set memory.commit_every_steps=10 --out "$work/m"
[ -s "$work/m/memory_versions.png" ] && [ -s "$work/m/memory_versions.pdf" ] && [ -s "$work/m/memory_versions.csv" ] &&
  echo "ok   memory: the versions' figure and its data" || fail "memory figure files"
/usr/bin/python3 - "$work/m" <<'PY' && echo "ok   memory: one chain through the three trials, in seed order" || fail "memory summary"
import json, os, sys
out = sys.argv[1]
s = json.load(open(os.path.join(out, "summary.json")))
m = s["memory"]
assert m["name"] == "home", m
v = m["versions"]
assert [x["version"] for x in v] == list(range(1, len(v) + 1)) and v[0]["reason"] == "created", v
for a, b in zip(v, v[1:]):
    assert b["parent_model_id"] == a["model_id"] and b["reason"] == "learnt", (a, b)
    assert b["clips_learned"] == a["clips_learned"] + b["steps"], (a, b)
seeds = [x["seed"] for x in v[1:]]
assert seeds == sorted(seeds) and set(seeds) == {1, 2, 3}, seeds  # one learner at a time, in seed order
for seed in (1, 2, 3):
    report = json.load(open(os.path.join(out, "trials", f"lstm-learning-seed{seed}", "report.json")))
    first = next(i for i, x in enumerate(v) if x["seed"] == seed)
    # each trial starts from the last version before its own first
    assert report["summary"]["model_id"] == v[first - 1]["model_id"], (seed, report["summary"]["model_id"], v[first - 1])
    rows = [x for x in v if x["seed"] == seed]
    assert all(x["anomaly_rooms"] == report["summary"]["anomaly_rooms_explored"] for x in rows), rows
PY

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
