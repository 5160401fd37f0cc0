#!/usr/bin/env bash
# The server's memories as a researcher uses them, vemx-server and the clients as separate processes: `vemx
# memory` and `python3 -m vemx memory` (the Python package, PROTOCOL.md §5.7), and a server killed with SIGKILL while a
# learning trial commits a version every step: after the restart the previous version (or the one that was
# being written, whole) is current, every model the store lists reads back with its sha256, no temporary
# file is left, the trial is marked interrupted and the memory takes a new learner.
set -u
server_bin="$1"
vemx="$2"
python_dir="$3"  # the Python package (python/)
. "$(dirname "$0")/../support/cli_test_lib.sh"
py() { PYTHONPATH="$python_dir" /usr/bin/python3 -m vemx --server "$addr" "$@"; }

start_server
expect create 0 "memory lab (convlstm): version 1, model" -- "$vemx" --server "$addr" memory create lab --from baseline-convlstm
expect create-taken 1 "ALREADY_EXISTS: create_memory.name: a memory 'lab' exists already" -- "$vemx" --server "$addr" memory create lab --from baseline-convlstm
expect create-bad-name 1 "INVALID_ARGUMENT: create_memory.name" -- "$vemx" --server "$addr" memory create "Lab Two" --from baseline-convlstm
expect create-no-model 1 "NOT_FOUND: create_memory.from" -- "$vemx" --server "$addr" memory create two --from nothing
expect list 0 "lab  *convlstm  *1 " -- "$vemx" --server "$addr" memory list
expect trial-on-memory 0 "ended: time_limit (finished)" -- "$vemx" --server "$addr" trial start --condition lstm-learning --seed 2 --minutes 0.3 --memory lab --watch
expect history 0 "2 [0-9a-f]\{12\}   [0-9a-f]\{12\}   learnt   t000001" -- "$vemx" --server "$addr" memory history lab
expect trial-list-memory 0 "lstm-learning" -- "$vemx" --server "$addr" trial list
expect snapshot 0 "tagged day1: memory lab version 2" -- "$vemx" --server "$addr" memory snapshot lab --tag day1
expect model-list-tag 0 "day1" -- "$vemx" --server "$addr" model list
expect reset 0 "reset: memory lab version 3" -- "$vemx" --server "$addr" memory reset lab --to v1
expect reset-vae 1 "INCOMPATIBLE_MODEL: reset_memory.to" -- "$vemx" --server "$addr" memory reset lab --to baseline-vae
expect wrong-condition 2 "^vemx: --memory: a memory is for the lstm-inference and lstm-learning conditions, not frontier$" -- \
  "$vemx" --server "$addr" trial start --condition frontier --memory lab
# The Python client, from the manual alone
py memory history lab >"$work/history.json" || fail "python memory history"
/usr/bin/python3 - "$work/history.json" <<'PY' && echo "ok   python history: three versions, their parents and reasons" || fail "python history"
import json, sys
h = json.load(open(sys.argv[1]))
assert [v["version"] for v in h] == [1, 2, 3], h
assert [v["reason"] for v in h] == ["created", "learnt", "reset"], h
assert h[1]["parent_model_id"] == h[0]["model_id"] and h[2]["model_id"] == h[0]["model_id"], h
assert h[2]["parent_model_id"] == h[1]["model_id"] and h[1]["trial_id"] == "t000001", h
assert all(isinstance(v["held_out_ssim"], float) for v in h), h
PY
py memory create two --from baseline-convlstm | grep -q '"name": "two"' && echo "ok   python memory create" || fail "python memory create"
py memory delete two | grep -q '"deleted": "two"' && echo "ok   python memory delete" || fail "python memory delete"
py memory history two >/dev/null 2>"$work/err"
[ $? -eq 1 ] && grep -q "NOT_FOUND" "$work/err" && echo "ok   python: a deleted memory is NOT_FOUND" || fail "python deleted memory"

# SIGKILL while a learning trial commits a version at every learning step.
"$vemx" --server "$addr" trial start --condition lstm-learning --seed 3 --minutes 5 --memory lab --set memory.commit_every_steps=1 >/dev/null ||
  fail "start the committing trial"
for _ in $(seq 600); do
  [ "$(grep -c 'memory lab version' "$work/server.log")" -ge 5 ] && break
  sleep 0.05
done
sleep 0.3  # into the next commit: a commit (weights, their hash, the held-out clips) takes most of a step
kill -KILL "$server_pid"
wait "$server_pid" 2>/dev/null
server_pid=""
last_logged=$(sed -n 's/.*memory lab version \([0-9]*\):.*/\1/p' "$work/server.log" | tail -1)
tmp_left=$(find "$work/data/models/objects" -name '*.tmp' | wc -l)
echo "     killed after version $last_logged was logged; $tmp_left temporary file(s) of a write cut short"
start_server
"$vemx" --server "$addr" --json memory history lab >"$work/after.json" || fail "history after the crash"
"$vemx" --server "$addr" --json model list >"$work/models.json" || fail "model list after the crash"
/usr/bin/python3 - "$work/after.json" "$last_logged" <<'PY' && echo "ok   after SIGKILL the chain is whole: the last version committed (or the one being written, whole) is current" || fail "chain after SIGKILL"
import json, sys
h = json.load(open(sys.argv[1]))["versions"]
last = int(sys.argv[2])
assert [v["version"] for v in h] == list(range(1, len(h) + 1)), h
assert len(h) in (last, last + 1), (len(h), last)
for a, b in zip(h, h[1:]):
    assert b["parent_model_id"] == a["model_id"], (a, b)
PY
ok=1
for id in $(/usr/bin/python3 -c "import json,sys; print(' '.join(m['id'] for m in json.load(open(sys.argv[1]))))" "$work/models.json"); do
  "$vemx" --server "$addr" model download "$id" "$work/dl.pt" >/dev/null 2>&1 || { ok=0; echo "    model $id does not read back"; }
  [ "$(sha256sum "$work/dl.pt" | cut -d' ' -f1)" = "$id" ] || { ok=0; echo "    model $id: wrong bytes"; }
done
[ $ok -eq 1 ] && echo "ok   every model the store lists reads back with its sha256" || fail "models after SIGKILL"
[ -z "$(find "$work/data/models/objects" -name '*.tmp')" ] && echo "ok   no temporary file is left" || fail "a .tmp file is left"
expect interrupted 0 "t000002 *interrupted" -- "$vemx" --server "$addr" trial list
expect no-learner 0 "lab  *convlstm .* -$" -- "$vemx" --server "$addr" memory list
current=$("$vemx" --server "$addr" --json memory list | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)[0]['model_id'])")
"$vemx" --server "$addr" trial start --condition lstm-learning --seed 4 --minutes 0.05 --memory lab >/dev/null || fail "a new learner after the crash"
"$vemx" --server "$addr" --json trial list | /usr/bin/python3 -c "
import json, sys
t = [t for t in json.load(sys.stdin) if t['trial_id'] == 't000003'][0]
assert t['model'] == sys.argv[1], (t, sys.argv[1])" "$current" && echo "ok   the next learner starts from the current version" || fail "next learner's model"

[ "$failures" -eq 0 ] && echo "all memory CLI checks passed" || echo "$failures memory CLI check(s) failed"
exit $((failures > 0))
