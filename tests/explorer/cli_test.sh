#!/usr/bin/env bash
# vemx-explore end to end: a short trial writes a report that an independent JSON Schema validator
# (Debian's python3-jsonschema) accepts; bad input exits 2 and writes nothing.
set -u
explore="$1"
schema="$2"
defaults="$3"
. "$(dirname "$0")/../support/cli_test_lib.sh"

expect run 0 "frontier seed 2: 4.0 min, 1 rooms explored" -- "$explore" --world eight_rooms --condition frontier --seed 2 --minutes 4 --out "$work/trial"
/usr/bin/python3 - "$schema" "$work/trial/report.json" <<'PY' && echo "ok   report.json matches its schema" || fail "report.json does not match its schema"
import json, sys
import jsonschema
schema = json.load(open(sys.argv[1]))
report = json.load(open(sys.argv[2]))
jsonschema.Draft202012Validator.check_schema(schema)
jsonschema.validate(report, schema, cls=jsonschema.Draft202012Validator)
s = report["summary"]
assert s["sim_time_s"] == 240.0 and s["condition"] == "frontier" and s["seed"] == 2, s
assert len(report["time_series"]) == 241
assert report["rooms"] and report["rooms"][0]["explored"], report["rooms"]
PY
expect run-lstm 0 "lstm-inference seed 4: 0.5 min" -- "$explore" --condition lstm-inference --seed 4 --minutes 0.5 --set memory.score_every_ticks=5 --out "$work/lstm"
/usr/bin/python3 - "$schema" "$work/lstm/report.json" <<'PY' && echo "ok   an lstm-inference report matches the schema, with SSIM" || fail "lstm-inference report"
import json, sys
import jsonschema
report = json.load(open(sys.argv[2]))
jsonschema.validate(report, json.load(open(sys.argv[1])), cls=jsonschema.Draft202012Validator)
ssim = [t["ssim"] for t in report["time_series"] if t["ssim"] is not None]
assert len(ssim) == 30 and all(0.5 < v <= 1.0 for v in ssim), ssim
assert len(report["summary"]["model_id"]) == 64 and report["model_swaps"] == []
PY
head -c 8 "$work/trial/map.png" | od -An -tx1 | tr -d ' \n' | grep -q '^89504e470d0a1a0a$' && echo "ok   map.png" || fail "map.png is not a PNG"

# Ctrl-C (SIGINT) and SIGTERM stop the trial as the server's stop does: a partial report (end stopped) and
# its map are written, then the exit is 128 + the signal. It once exited 130 with an empty --out folder.
/usr/bin/python3 - "$explore" "$work" <<'PY' && echo "ok   SIGINT and SIGTERM: a stopped report and map, exit 130 and 143" || fail "stop by signal"
import json, os, signal, subprocess, sys, time
explore, work = sys.argv[1], sys.argv[2]
for sig, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
    out = os.path.join(work, "stopped-" + sig.name)
    p = subprocess.Popen([explore, "--condition", "frontier", "--seed", "3", "--minutes", "600", "--out", out],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stdout.readline()
    assert first == "vemx-explore: eight_rooms, condition frontier, seed 3, 600.0 min of robot time\n", first
    time.sleep(0.5)  # a 600-minute trial is still running
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == code, (sig.name, p.returncode, stdout, stderr)
    name = "Ctrl-C (SIGINT)" if sig == signal.SIGINT else "SIGTERM"
    assert stderr == f"vemx-explore: stopped by {name}; the partial report and map are written\n", stderr
    assert ", end stopped, " in stdout, stdout
    s = json.load(open(os.path.join(out, "report.json")))["summary"]
    assert s["end_reason"] == "stopped" and 0 < s["sim_time_s"] < 600 * 60, s
    with open(os.path.join(out, "map.png"), "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n", "map.png"
PY
expect unknown-world 2 "no shipped world of that name" -- "$explore" --world atlantis --out "$work/a"
expect mistyped-world 2 "^vemx-explore: eight_room: no shipped world of that name and no such file; did you mean eight_rooms? (shipped: eight_rooms, " -- "$explore" --world eight_room --out "$work/a"
# tick_hz 100 once left the robot standing ("0.0 min ... path 0.0 m"), tick_hz 20 reported 0.8 min.
expect tick-hz-100 0 "frontier seed 3: 1.0 min, .* path [1-9][0-9.]* m, 0 bumps, end time_limit" -- "$explore" --seed 3 --minutes 1 --set tick_hz=100 --out "$work/hz100"
expect tick-hz-20 0 "frontier seed 3: 1.0 min, .* path [1-9][0-9.]* m, 0 bumps, end time_limit" -- "$explore" --seed 3 --minutes 1 --set tick_hz=20 --out "$work/hz20"
# The names --print-config prints under trial: are the names --set takes; the config file's own spelling is
# answered with the name, and minutes (listed there too) with the option that gives it.
expect set-as-printed 0 "frontier seed 3: 0.1 min" -- "$explore" --seed 3 --minutes 0.1 --set exploration.map.resolution_m=0.1 --out "$work/printed"
/usr/bin/python3 -c "import json, sys; sys.exit(json.load(open('$work/printed/report.json'))['settings']['exploration.map.resolution_m'] != '0.1')" \
  && echo "ok   the report records the setting by the same name" || fail "set-as-printed: the report's settings"
expect set-config-spelling 2 "exploration.map.resolution_m: no such trial setting; did you mean exploration.map.resolution_m? (settings are named without the config file's 'trial.'" -- "$explore" --set trial.exploration.map.resolution_m=0.1 --out "$work/a"
expect set-minutes 2 "^vemx-explore: --set minutes: not a trial setting: give the trial's --minutes (StartTrial's minutes)$" -- "$explore" --set minutes=0.1 --out "$work/a"
expect set-typo 2 "exploration.frontier.gain_scal: no such trial setting; did you mean exploration.frontier.gain_scale? (vemx-server --print-config lists them all under trial:)" -- "$explore" --set exploration.frontier.gain_scal=2 --out "$work/a"
expect unknown-condition 2 "unknown condition 'random'" -- "$explore" --condition random --out "$work/a"
expect condition-wrong-model 2 "^vemx-explore: --model: the lstm-inference condition needs a convlstm model, not a vae$" -- "$explore" --condition lstm-inference --model "$defaults/baseline-vae.pt" --out "$work/a"
expect frontier-takes-no-model 2 "frontier condition uses no model" -- "$explore" --model "$defaults/baseline-vae.pt" --out "$work/a"
expect missing-model 2 "cannot be read" -- "$explore" --condition vae --model "$work/none.pt" --out "$work/a"
expect bad-setting 2 "curiosity.mode: 'curious' is not paper or reference" -- "$explore" --set curiosity.mode=curious --out "$work/a"
expect zero-minutes 2 "^vemx-explore: --minutes: must be positive$" -- "$explore" --minutes 0 --out "$work/a"
expect negative-minutes 2 "^vemx-explore: --minutes: must be positive$" -- "$explore" --minutes -3 --out "$work/a"
expect negative-seed 2 "seed" -- "$explore" --seed -1 --out "$work/a"
expect text-seed 2 "seed" -- "$explore" --seed three --out "$work/a"
expect huge-seed 2 "seed" -- "$explore" --seed 99999999999999999999999 --out "$work/a"
expect no-out 2 "out: required" -- "$explore" --seed 1
touch "$work/file"
expect unwritable-out 2 "out: cannot write" -- "$explore" --minutes 1 --out "$work/file/trial"
[ ! -e "$work/a" ] && echo "ok   nothing written on refusal" || fail "a refused run wrote $work/a"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
