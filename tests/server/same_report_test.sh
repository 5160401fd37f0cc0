#!/usr/bin/env bash
# One trial, two front doors: the same request through vemx-server (started by the vemx CLI) and through
# vemx-explore gives the same report, field for field, but for the wall-clock times. Both make the trial the
# one way (explorer::HostedRun), so nothing of the hosted trial (its rooms, their source) can differ.
set -u
server_bin="$1"
vemx="$2"
explore="$3"
. "$(dirname "$0")/../support/cli_test_lib.sh"

start_server
n=0
for trial in "frontier 4 1" "lstm-inference 6 0.5"; do
  set -- $trial
  n=$((n + 1))
  id=$(printf "t%06d" "$n")
  expect "server-$1" 0 "ended: time_limit" -- "$vemx" --server "$addr" trial start --world eight_rooms --condition "$1" --seed "$2" --minutes "$3" \
    --set exploration.frontier.gain_scale=1.5 --watch
  "$vemx" --server "$addr" report "$id" --json >"$work/server-$1.json" || fail "report $id --json"
  expect "explore-$1" 0 "wrote" -- "$explore" --world eight_rooms --condition "$1" --seed "$2" --minutes "$3" \
    --set exploration.frontier.gain_scale=1.5 --out "$work/explore-$1"
  /usr/bin/python3 - "$work/server-$1.json" "$work/explore-$1/report.json" <<'PY' && echo "ok   $1: the server's report is vemx-explore's" || fail "$1: the reports differ"
import json, sys
server, explore = (json.load(open(f)) for f in sys.argv[1:3])
for r in (server, explore):
    r["summary"].pop("wall_time_s")  # how long the machine took, not what the robot did
def diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                yield f"{path}.{k}: only in {'the server' if k in a else 'vemx-explore'}"
            else:
                yield from diff(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            yield from diff(x, y, f"{path}[{i}]")
    elif a != b:
        yield f"{path}: {str(a)[:80]} != {str(b)[:80]}"
differences = list(diff(server, explore))
print("\n".join(differences[:20]))
assert not differences, f"{len(differences)} differences"
assert server["rooms_source"] == "world eight_rooms", server["rooms_source"]
assert server["settings"]["exploration.frontier.gain_scale"] == "1.5", server["settings"].get("exploration.frontier.gain_scale")
PY
done
echo "$failures failure(s)"
[ "$failures" -eq 0 ]
