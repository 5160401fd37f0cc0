#!/usr/bin/env bash
# vemx-server, the vemx CLI and the Python client as separate processes, as a researcher uses them:
# status, trials watched live, reports as JSON (checked against the schema), CSV and PNG, models up and down,
# every exit code, SIGTERM keeping a partial report across a restart, the start-up refusals, and a recorded
# trial fetched as MCAP by both clients and read back by vemx-memory.
set -u
server_bin="$1"
vemx="$2"
schema="$3"
python_dir="$4"  # the Python package (python/), run as `python3 -m vemx`
memory="$5"   # vemx-memory, which reads a recording as a bag
models="$6"   # the shipped checkpoints
. "$(dirname "$0")/../support/cli_test_lib.sh"
pyvemx() { PYTHONPATH="$python_dir" /usr/bin/python3 -m vemx "$@"; }

start_server
expect status 0 "vemx-server 0.1.0" -- "$vemx" --server "$addr" status
# One server per data directory: a second is refused, naming the folder and the PID that holds it (exit 1:
# could not start), before it opens anything there.
expect data-dir-in-use 1 "vemx-server: error: data: '$work/data' is in use by another vemx-server (PID $server_pid); stop that server first, or give this one another --data" -- \
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --workers 1
expect status-options-after 0 "baseline-convlstm" -- "$vemx" status --server "$addr"
"$vemx" --server "$addr" --json status | /usr/bin/python3 -c "import json,sys; s=json.load(sys.stdin); assert s['workers']==2 and len(s['models'])==2, s" \
  && echo "ok   status --json" || fail "status --json"

expect trial-watch 0 "ended: time_limit (finished)" -- "$vemx" --server "$addr" trial start --world eight_rooms --condition frontier --seed 2 --minutes 1.5 --watch
expect trial-list 0 "t000001 *finished" -- "$vemx" --server "$addr" trial list
"$vemx" --server "$addr" report t000001 --json >"$work/report.json" || fail "report --json"
/usr/bin/python3 - "$schema" "$work/report.json" <<'PY' && echo "ok   report --json matches the report schema" || fail "report schema"
import json, sys, jsonschema
jsonschema.validate(json.load(open(sys.argv[2])), json.load(open(sys.argv[1])))
r = json.load(open(sys.argv[2]))
assert r["summary"]["seed"] == 2 and r["summary"]["sim_time_s"] == 90.0, r["summary"]
PY
expect report 0 "rooms explored" -- "$vemx" --server "$addr" report t000001 --png "$work/png"
head -c 8 "$work/png/map.png" | od -An -tx1 | tr -d ' \n' | grep -q '^89504e470d0a1a0a$' && echo "ok   report --png" || fail "report --png"
# The final map as Nav2's map_saver writes it, beside map.png: a P5 PGM of the three map_saver values and the
# YAML that names it, read here without vemx's code.
/usr/bin/python3 - "$work/png" <<'PY' && echo "ok   report --png: map.pgm + map.yaml as map_saver writes them" || fail "report --png: map.pgm/map.yaml"
import sys, yaml, numpy as np
d = sys.argv[1]
y = yaml.safe_load(open(d + "/map.yaml"))
assert y["image"] == "map.pgm" and y["mode"] == "trinary" and y["resolution"] == 0.05 and y["negate"] == 0, y
assert y["occupied_thresh"] == 0.65 and len(y["origin"]) == 3 and y["origin"][2] == 0, y
data = open(d + "/map.pgm", "rb").read()
fields, rest = [], data
while len(fields) < 4:  # P5, width, height, maxval; '#' comments between them
    rest = rest.lstrip()
    if rest.startswith(b"#"):
        rest = rest.split(b"\n", 1)[1]
        continue
    token, rest = rest.split(None, 1) if len(fields) < 3 else (rest.split(None, 1)[0], rest.split(b"\n", 1)[1])
    fields.append(token)
assert fields[0] == b"P5" and int(fields[3]) == 255, fields
w, h = int(fields[1]), int(fields[2])
cells = np.frombuffer(rest, dtype=np.uint8)
assert cells.size == w * h and set(np.unique(cells)) <= {0, 205, 254}, (cells.size, w * h, np.unique(cells))
assert (cells == 254).sum() > 100 and (cells == 0).sum() > 10, "a 90 s trial maps free space and walls"
PY
expect report-csv 0 "t_s,x,y,yaw,coverage_m2,room,ssim" -- "$vemx" --server "$addr" report t000001 --csv
expect map 0 "wrote" -- "$vemx" --server "$addr" map t000001 --png "$work/map.png"
cmp -s "$work/map.png" "$work/png/map.png" && echo "ok   map --png is the report's map" || fail "map --png"

expect model-list 0 "baseline-vae" -- "$vemx" --server "$addr" model list
expect model-download 0 "wrote" -- "$vemx" --server "$addr" model download baseline-convlstm "$work/m.pt"
[ -s "$work/m.pt" ] && grep -q '"architecture": "convlstm"' "$work/m.pt.json" && echo "ok   downloaded weights and manifest" || fail "download files"
expect model-upload 0 "stored" -- "$vemx" --server "$addr" model upload "$work/m.pt" --tag mine
expect model-tag 0 "tagged" -- "$vemx" --server "$addr" model tag mine second
expect model-swap-role 0 "swapped in" -- "$vemx" --server "$addr" model swap mine --role baseline-convlstm
expect model-swap-wrong-architecture 1 "INCOMPATIBLE_MODEL" -- "$vemx" --server "$addr" model swap baseline-vae --role baseline-convlstm
cp "$work/m.pt" "$work/bad.pt"
cp "$work/m.pt.json" "$work/bad.pt.json"
printf 'x' | dd of="$work/bad.pt" bs=1 seek=1000 conv=notrunc 2>/dev/null
expect model-upload-corrupt 1 "CHECKSUM_MISMATCH" -- "$vemx" --server "$addr" model upload "$work/bad.pt"
expect model-upload-missing 2 "cannot read" -- "$vemx" --server "$addr" model upload "$work/none.pt"

expect lstm-watch 0 "ssim 0\.[0-9]" -- "$vemx" --server "$addr" trial start --condition lstm-inference --seed 3 --minutes 0.5 --set memory.score_every_ticks=5 --watch
expect swap-ended-trial 1 "FAILED_PRECONDITION" -- "$vemx" --server "$addr" model swap baseline-convlstm --trial t000001
expect unknown-world 1 "NOT_FOUND" -- "$vemx" --server "$addr" trial start --world atlantis
expect unknown-condition 2 "^vemx: --condition: unknown condition 'telepathy' (known: frontier, vae, lstm-inference, lstm-learning)$" -- "$vemx" --server "$addr" trial start --condition telepathy
expect bad-setting 2 "vemx: --set exploration.frontier.gain_scale: 'lots' is not a number" -- "$vemx" --server "$addr" trial start --set exploration.frontier.gain_scale=lots
expect stop-unknown 1 "NOT_FOUND" -- "$vemx" --server "$addr" trial stop t999999
expect report-unknown 1 "NOT_FOUND" -- "$vemx" --server "$addr" report t999999
expect bad-server 2 "HOST:PORT" -- "$vemx" --server nowhere status
expect no-server 3 "cannot connect" -- "$vemx" --server 127.0.0.1:1 status
expect no-subcommand 2 "" -- "$vemx" --server "$addr"
expect swap-needs-target 2 "give --role or --trial" -- "$vemx" --server "$addr" model swap mine
expect help-exit-codes 0 "3 connection failed" -- "$vemx" --help

expect python-run 0 "report: .* rooms explored" -- pyvemx --server "$addr" run --seed 4 --minutes 1 --out "$work/py"
[ -s "$work/py/report.json" ] && [ -s "$work/py/map.png" ] && echo "ok   python client wrote the report" || fail "python client files"
expect python-status 0 '"workers": 2' -- pyvemx --server "$addr" status
# A recorded trial: listed with its recording, fetched with the report, the same bytes through either client.
expect record-start 0 "ended: time_limit (finished)" -- "$vemx" --server "$addr" trial start --condition lstm-inference --seed 5 --minutes 0.2 --record --watch
rec=$("$vemx" --server "$addr" --json trial list | /usr/bin/python3 -c "import json,sys; t=[t for t in json.load(sys.stdin) if t['recorded']]; assert len(t)==1 and t[0]['recording_bytes']>0, t; print(t[0]['trial_id'])") \
  && echo "ok   trial list shows the one recorded trial" || fail "trial list recording"
expect trial-list-recording 0 "$rec .* MB" -- "$vemx" --server "$addr" trial list
expect report-mcap 0 "wrote $work/rec.mcap" -- "$vemx" --server "$addr" report "$rec" --mcap "$work/rec.mcap"
expect report-mcap-none 1 "FAILED_PRECONDITION: get_report.include_recording: trial t000001 was not recorded" -- "$vemx" --server "$addr" report t000001 --mcap "$work/none.mcap"
expect eval-recording 0 "windows of 121 frames" -- "$memory" eval --model "$models/baseline-convlstm.pt" --mcap "$work/rec.mcap" --csv "$work/rec.csv"
expect python-record 0 "recording.mcap" -- pyvemx --server "$addr" run --seed 5 --minutes 0.2 --condition lstm-inference --record --out "$work/pyrec"
# Same seed and settings: the same trial, the same recording but for the report's wall time, which it does not hold.
cmp -s "$work/rec.mcap" "$work/pyrec/recording.mcap" && echo "ok   the same trial twice records the same bytes" || fail "recordings differ"
expect python-refused 1 "NOT_FOUND" -- pyvemx --server "$addr" run --world atlantis --out "$work/x"

# A 10-hour trial, once it runs: its id. Arguments go to trial start.
start_long_trial() {
  local id
  id=$("$vemx" --server "$addr" --json trial start --seed 9 --minutes 600 "$@" | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['trial_id'])")
  for _ in $(seq 100); do
    "$vemx" --server "$addr" trial list | grep -q "$id *running" && break
    sleep 0.05
  done
  echo "$id"
}

# SIGTERM while a trial runs: its partial report is kept, marked interrupted, across a restart.
long=$(start_long_trial)
sleep 0.3
stop_server && echo "ok   SIGTERM: clean exit" || fail "SIGTERM exit code"
grep -q "stopping: interrupting running trials" "$work/server.log" && echo "ok   SIGTERM: trials interrupted" || fail "no interruption logged"
# A data directory from before the server kept the Nav2 map files: its trials table lacks their columns.
/usr/bin/python3 -c "
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
db.execute('ALTER TABLE trials DROP COLUMN map_pgm'); db.execute('ALTER TABLE trials DROP COLUMN map_yaml'); db.commit()" "$work/data/trials.sqlite" ||
  fail "could not make an old trials table"
start_server
expect restart-keeps-report 0 "time_limit" -- "$vemx" --server "$addr" report t000001
rm -rf "$work/old-png"
expect old-report-png 0 "wrote $work/old-png/map.png$" -- "$vemx" --server "$addr" report t000001 --png "$work/old-png"
[ -s "$work/old-png/map.png" ] && [ ! -e "$work/old-png/map.pgm" ] && echo "ok   an old data directory: its reports as they were, without map.pgm" ||
  fail "old data directory: $(ls "$work/old-png")"
expect restart-interrupted 0 '"end_reason": "interrupted"' -- "$vemx" --server "$addr" report "$long" --json
expect restart-keeps-models 0 "second" -- "$vemx" --server "$addr" model list

# SIGKILL while a trial runs (PROTOCOL.md §5.3): at the next start it is interrupted, and its robot time and
# rooms are its progress as stored while it ran (at most 2 s old), not zero. It was recorded: its recording,
# never closed, stays readable up to its last complete chunk (§5.2), and vemx-memory says where it stops.
crashed=$(start_long_trial --condition lstm-inference --record)
sleep 3
kill -KILL "$server_pid"
wait "$server_pid" 2>/dev/null
server_pid=""
start_server  # the lock went with the killed process: nothing stale blocks the restart
"$vemx" --server "$addr" --json trial list | /usr/bin/python3 -c "
import json, sys
t = [t for t in json.load(sys.stdin) if t['trial_id'] == sys.argv[1]][0]
assert t['state'] == 'interrupted' and t['error'] == 'the server stopped while it ran', t
assert 0 < t['sim_time_s'] < 36000, t
assert t['recorded'] and t['recording_bytes'] > 0, t" "$crashed" && echo "ok   SIGKILL: interrupted, with its stored progress" || fail "SIGKILL: progress"
expect killed-recording 0 "cut short: .*read up to the last complete chunk" -- "$memory" eval --model "$models/baseline-convlstm.pt" --mcap "$work/data/recordings/$crashed.mcap" --csv "$work/killed.csv"
[ "$(wc -l <"$work/killed.csv")" -gt 100 ] && echo "ok   the killed trial's recording scores its frames" || fail "killed recording: too few windows"
# What the server kept is fetchable (PROTOCOL.md §7): GetReport with include_recording sends the killed trial's
# recording, which has no report, byte for byte as it lies in DATA/recordings, under its sha256.
PYTHONPATH="$python_dir" /usr/bin/python3 - "$addr" "$crashed" "$work/data/recordings/$crashed.mcap" "$work/kept" <<'PY' && echo "ok   SIGKILL: its recording is served as kept" || fail "SIGKILL: recording not served"
import sys
import vemx
with vemx.Client(sys.argv[1]) as client:
    files = client.download_report(sys.argv[2], sys.argv[4], recording=True)  # each file's size and SHA-256 checked
header = files.header
assert header.trial.state == "interrupted", header.trial
assert [f.name for f in header.files] == ["recording.mcap"], header.files
got, kept = files.paths["recording.mcap"].read_bytes(), open(sys.argv[3], "rb").read()
assert len(got) == len(kept) == header.files[0].size > 0 and got == kept, (len(got), len(kept), header.files[0].size)
PY
expect killed-report-mcap 0 "trial $crashed has no report (interrupted: the server stopped while it ran); only its recording was written" -- \
  "$vemx" --server "$addr" report "$crashed" --mcap "$work/killed.mcap"
cmp -s "$work/killed.mcap" "$work/data/recordings/$crashed.mcap" && echo "ok   SIGKILL: vemx report --mcap writes the recording kept" || fail "SIGKILL: report --mcap"
expect killed-report 1 "FAILED_PRECONDITION: get_report.trial_id: trial $crashed has no report (interrupted); its recording is kept: ask with include_recording (vemx report $crashed --mcap FILE)" -- \
  "$vemx" --server "$addr" report "$crashed"
stop_server

# Start-up refusals and the config.
expect no-token-off-loopback 2 "needs --token-file" -- "$server_bin" --listen 0.0.0.0:0 --data "$work/data"
expect print-config 0 "potential_scale: 3" -- "$server_bin" --print-config
printf 'workers: 2\ncolour: blue\n' >"$work/bad.yaml"
expect bad-config 2 "bad.yaml:2: colour: no such field" -- "$server_bin" --config "$work/bad.yaml"
echo "s3cret" >"$work/token"
chmod 644 "$work/token"
expect token-open-to-others 2 "token_file: '$work/token' is open to other users (mode 0644); make it private: chmod 600" -- \
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --token-file "$work/token"
chmod 600 "$work/token"
expect clear-off-loopback 2 "the token would cross the network in clear: give --tls-cert and --tls-key, or --insecure" -- \
  "$server_bin" --listen 0.0.0.0:0 --data "$work/data" --token-file "$work/token"
start_server --token-file "$work/token"
expect token-missing 1 "UNAUTHENTICATED: start_trial: needs the server's token, and no token was given: give the server's token file with --token-file FILE" -- \
  "$vemx" --server "$addr" trial start --minutes 0.1
(umask 077 && echo "guess" >"$work/wrong-token")
expect token-wrong 1 "UNAUTHENTICATED: start_trial: needs the server's token, and the token given is wrong: check the file given with --token-file (its first line must be the server's token)" -- \
  "$vemx" --server "$addr" --token-file "$work/wrong-token" trial start --minutes 0.1
expect token-given 0 "started" -- "$vemx" --server "$addr" --token-file "$work/token" trial start --minutes 0.1
expect port-in-use 1 "cannot bind" -- "$server_bin" --listen "$addr" --data "$work/data3" --workers 1
stop_server

# TLS, with a self-signed certificate for localhost and 127.0.0.1 made here.
(umask 077 && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 -subj /CN=localhost \
  -addext "subjectAltName=DNS:localhost,IP:127.0.0.1" -keyout "$work/key.pem" -out "$work/cert.pem" 2>/dev/null) || fail "openssl req"
(umask 077 && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 -subj /CN=other \
  -addext "subjectAltName=DNS:other.example" -keyout "$work/other-key.pem" -out "$work/other.pem" 2>/dev/null) || fail "openssl req (other)"
expect tls-cert-without-key 2 "tls_cert_file: tls_key_file is given without it" -- "$server_bin" --tls-key "$work/key.pem" --print-config
expect tls-key-not-the-certs 2 "tls_key_file: '$work/other-key.pem' is not the key of the certificate" -- \
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --tls-cert "$work/cert.pem" --tls-key "$work/other-key.pem"
chmod 640 "$work/key.pem"
expect tls-key-open-to-others 2 "tls_key_file: '$work/key.pem' is open to other users (mode 0640)" -- \
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --tls-cert "$work/cert.pem" --tls-key "$work/key.pem"
chmod 600 "$work/key.pem"
start_server --tls-cert "$work/cert.pem" --tls-key "$work/key.pem" --token-file "$work/token"
grep -q "listening on $addr (TLS)" "$work/server.log" && echo "ok   tls: the log says the port speaks TLS" || fail "tls: log"
expect tls-status 0 "vemx-server 0.1.0" -- "$vemx" --server "$addr" --ca "$work/cert.pem" status
expect tls-by-name 0 "vemx-server 0.1.0" -- "$vemx" --server "localhost:$port" --tls --ca "$work/cert.pem" status
expect tls-token 0 "started" -- "$vemx" --server "$addr" --ca "$work/cert.pem" --token-file "$work/token" trial start --minutes 0.1
expect tls-untrusted 3 "TLS handshake with $addr failed: certificate verify failed (the server's certificate is not signed by a trusted CA, or not issued for 127.0.0.1)" -- "$vemx" --server "$addr" --tls status
expect tls-wrong-ca 3 "certificate verify failed" -- "$vemx" --server "$addr" --ca "$work/other.pem" status
expect tls-plain-client 3 "TLS_REQUIRED: this port speaks TLS" -- "$vemx" --server "$addr" status
expect tls-python 0 '"workers": 2' -- pyvemx --server "$addr" --ca "$work/cert.pem" status
expect tls-python-plain 1 "TLS_REQUIRED" -- pyvemx --server "$addr" status
expect tls-python-untrusted 3 "CERTIFICATE_VERIFY_FAILED" -- pyvemx --server "$addr" --tls status
stop_server
start_server --tls-cert "$work/other.pem" --tls-key "$work/other-key.pem"
expect tls-not-issued-for-host 3 "certificate verify failed" -- "$vemx" --server "$addr" --ca "$work/other.pem" status
stop_server
start_server
expect tls-to-plain-port 3 "the server's port speaks plain TCP, not TLS" -- "$vemx" --server "$addr" --ca "$work/cert.pem" status
expect tls-python-to-plain-port 3 "the server's port speaks plain TCP, not TLS" -- pyvemx --server "$addr" --ca "$work/cert.pem" status
stop_server

# A world file of one's own, through the server (PROTOCOL.md §5.2): in the server's worlds folder (DATA/worlds
# here), NAME.yaml is world NAME and trials run in it; a path is refused saying where a world file goes; a file
# the server cannot take stops its start with FILE:LINE (exit 2, a bad config).
mkdir -p "$work/data/worlds"
square_world "$work/data/worlds/square_room.yaml" square_room 2 1 0.78
start_server
grep -q "worlds folder $work/data/worlds: square_room" "$work/server.log" && echo "ok   world file: listed at start" || fail "world file: not in the log"
expect world-file-trial 0 "ended: explored (finished)" -- "$vemx" --server "$addr" trial start --world square_room --condition frontier --seed 1 --minutes 0.1 --watch
expect world-file-path 1 "NOT_FOUND: world: no world '$work/square_room.yaml' (shipped: .*; in the server's worlds folder: square_room). The server does not read a client's files: put the world file in the server's worlds folder" -- \
  "$vemx" --server "$addr" trial start --world "$work/square_room.yaml" --minutes 0.1
stop_server
sed -e 's/floor_surface: floor/floor_surface: carpet/' -e 's/name: square_room/name: bad/' "$work/data/worlds/square_room.yaml" >"$work/data/worlds/bad.yaml"
expect world-file-refused 2 "^vemx-server: worlds_dir: $work/data/worlds/bad.yaml:2: field 'floor_surface': unknown surface 'carpet'$" -- \
  "$server_bin" --listen 127.0.0.1:0 --data "$work/data" --workers 1
rm "$work/data/worlds/bad.yaml"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
