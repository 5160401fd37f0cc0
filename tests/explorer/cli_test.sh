#!/usr/bin/env bash
# vemx-explore end to end: a short trial writes a report that an independent JSON Schema validator
# (Debian's python3-jsonschema) accepts; bad input exits 2 and writes nothing.
set -u
explore="$1"
schema="$2"
defaults="$3"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/../support/expect.sh"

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

expect unknown-world 2 "no shipped world of that name" -- "$explore" --world atlantis --out "$work/a"
expect unknown-condition 2 "unknown condition 'random'" -- "$explore" --condition random --out "$work/a"
expect condition-wrong-model 2 "needs a convlstm checkpoint, not a vae" -- "$explore" --condition lstm-inference --model "$defaults/baseline-vae.pt" --out "$work/a"
expect frontier-takes-no-model 2 "frontier condition uses no model" -- "$explore" --model "$defaults/baseline-vae.pt" --out "$work/a"
expect missing-model 2 "cannot be read" -- "$explore" --condition vae --model "$work/none.pt" --out "$work/a"
expect bad-setting 2 "curiosity.mode: 'curious' is not paper or reference" -- "$explore" --set curiosity.mode=curious --out "$work/a"
expect zero-minutes 2 "minutes: must be a positive" -- "$explore" --minutes 0 --out "$work/a"
expect negative-minutes 2 "minutes: must be a positive" -- "$explore" --minutes -3 --out "$work/a"
expect negative-seed 2 "seed" -- "$explore" --seed -1 --out "$work/a"
expect text-seed 2 "seed" -- "$explore" --seed three --out "$work/a"
expect huge-seed 2 "seed" -- "$explore" --seed 99999999999999999999999 --out "$work/a"
expect no-out 2 "out: required" -- "$explore" --seed 1
touch "$work/file"
expect unwritable-out 2 "out: cannot write" -- "$explore" --minutes 1 --out "$work/file/trial"
[ ! -e "$work/a" ] && echo "ok   nothing written on refusal" || fail "a refused run wrote $work/a"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
