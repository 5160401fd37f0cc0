#!/usr/bin/env bash
# vemx-train and vemx-memory eval as a person uses them: a short training run writes a checkpoint and its
# manifest (and puts it into a store); eval scores every 10-frame window; training and scoring on a real video's
# frames; bad checkpoints and inputs exit 2.
set -u
train="$1"
memory="$2"
sim="$3"
shipped="$4"
shipped_vae="$5"
. "$(dirname "$0")/../support/cli_test_lib.sh"

expect train 0 "3 steps" -- "$train" --model convlstm --max-steps 3 --eval-every 1 --held-out 1 --out "$work/c.pt" --store "$work/store" --tag baseline-convlstm
[ -f "$work/c.pt.json" ] && grep -q '"architecture": "convlstm"' "$work/c.pt.json" && echo "ok   manifest" || fail "manifest"
id=$(/usr/bin/python3 -c "import json; print(json.load(open('$work/c.pt.json'))['id'])")
[ -f "$work/store/objects/$id.pt" ] && echo "ok   stored as $id" || fail "not in the store"
expect train-vae 0 "2 steps" -- "$train" --model vae --max-steps 2 --eval-every 1 --held-out 1 --out "$work/v.pt"
expect train-tag-needs-store 2 "needs --store" -- "$train" --model convlstm --tag x --out "$work/y.pt"
expect train-bad-model 2 "model" -- "$train" --model transformer --out "$work/y.pt"
expect train-bad-world 2 "no shipped world" -- "$train" --world atlantis --out "$work/y.pt"

mkdir -p "$work/frames" "$work/few"
for i in $(seq 0 11); do
  yaw=$(/usr/bin/python3 -c "print(3.14159 - 0.02 * $i)")
  "$sim" render --world eight_rooms --pose "-5.6,2.5,$yaw" --out "$work/frames/f$(printf %02d "$i").png" >/dev/null
done
cp "$work/frames/f0"[0-4].png "$work/few/"
expect eval 0 "3 windows of 12 frames" -- "$memory" eval --model "$work/c.pt" --frames "$work/frames" --csv "$work/out.csv" --plot "$work/plot.png"
[ "$(wc -l <"$work/out.csv")" -eq 4 ] && head -1 "$work/out.csv" | grep -q "window,first_frame,last_frame,ssim" && echo "ok   csv" || fail "csv"
head -c 8 "$work/plot.png" | od -An -tx1 | tr -d ' \n' | grep -q '^89504e470d0a1a0a$' && echo "ok   plot" || fail "plot"

expect rooms 0 '"kinds":{"dynamic_objects"' -- "$memory" rooms --model "$work/c.pt" --clips 2 --json
expect rooms-bad-world 2 "no shipped world" -- "$memory" rooms --model "$work/c.pt" --world atlantis
# The shipped baseline: plain rooms look familiar, the anomaly rooms less so.
"$memory" rooms --model "$shipped" --clips 5 --json >"$work/rooms.json" 2>&1 || fail "rooms with the shipped checkpoint"
/usr/bin/python3 - "$work/rooms.json" <<'PY' && echo "ok   shipped baseline: plain rooms above every anomaly kind" || fail "shipped baseline per-kind SSIM"
import json, sys
kinds = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])["kinds"]
plain = kinds["none"]["mean"]
print({k: round(v["mean"], 3) for k, v in kinds.items()})
assert plain > 0.95, plain
assert all(v["mean"] < plain for k, v in kinds.items() if k != "none"), kinds
PY
expect rooms-bad-from 2 "--from: hall not in {inside,doorway}" -- "$memory" rooms --model "$work/c.pt" --from hall
# From the hall, 1.5 m before each doorway (what the planner chooses on): the static anomalies still score below
# plain rooms, by less than from inside, and the output says where the clips were seen from.
"$memory" rooms --model "$shipped" --from doorway --clips 5 --json >"$work/rooms_doorway.json" 2>&1 || fail "rooms --from doorway"
/usr/bin/python3 - "$work/rooms.json" "$work/rooms_doorway.json" <<'PY' && echo "ok   shipped baseline from the doorway: static anomalies below plain rooms, less so than inside" || fail "rooms --from doorway"
import json, sys
inside, doorway = (json.loads(open(f).read().strip().splitlines()[-1]) for f in sys.argv[1:3])
assert inside["from"] == "inside" and doorway["from"] == "doorway", (inside["from"], doorway["from"])
k = doorway["kinds"]
print({name: round(v["mean"], 3) for name, v in k.items()})
for kind in ("vegetation", "static_objects"):
    assert k[kind]["mean"] < k["none"]["mean"], k
    assert k["none"]["mean"] - k[kind]["mean"] < inside["kinds"]["none"]["mean"] - inside["kinds"][kind]["mean"], kind
PY
# The motion control: the same rooms with every actor held still, side by side. Rooms without actors score the
# same in both worlds; the JSON gives each kind's motion effect, the world's mean less the control's.
"$memory" rooms --model "$shipped" --control eight_rooms_still --clips 3 --json >"$work/rooms_control.json" 2>&1 || fail "rooms --control"
/usr/bin/python3 - "$work/rooms_control.json" <<'PY' && echo "ok   rooms --control: the motion effect per kind, none where nothing moves" || fail "rooms --control"
import json, sys
out = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert out["control"] == "eight_rooms_still" and out["sweep_rad"] == 0.5, out
k = out["kinds"]
for kind in ("none", "static_objects", "vegetation"):
    assert k[kind]["motion_effect"] == 0.0 and k[kind]["control"]["mean"] == k[kind]["mean"], (kind, k[kind])
for kind in ("dynamic_people", "dynamic_objects"):
    assert k[kind]["motion_effect"] == k[kind]["mean"] - k[kind]["control"]["mean"] != 0.0, (kind, k[kind])
assert all("control" in r for r in out["rooms"]), out["rooms"]
PY
# The frozen twins: beside each window the same camera poses with every actor held where it is at the newest
# frame. Nothing but the actors' motion differs, so rooms without actors score alike to the last bit, and the
# VAE, which scores the newest frame alone, sees no motion anywhere; the ConvLSTM's lagged score sees the people.
"$memory" rooms --model "$shipped_vae" --frozen-control --clips 3 --json >"$work/rooms_frozen_vae.json" 2>&1 || fail "rooms --frozen-control (VAE)"
"$memory" rooms --model "$shipped" --frozen-control --score lagged --lag 3 --scored-frame 0 --align 12 --clips 6 --json \
  >"$work/rooms_frozen.json" 2>&1 || fail "rooms --frozen-control"
/usr/bin/python3 - "$work/rooms_frozen_vae.json" "$work/rooms_frozen.json" <<'PY' && echo "ok   rooms --frozen-control: motion alone, none for the VAE or where nothing moves" || fail "rooms --frozen-control"
import json, sys
vae, lstm = (json.loads(open(f).read().strip().splitlines()[-1]) for f in sys.argv[1:3])
assert vae["control"] == "frozen" and lstm["control"] == "frozen", (vae["control"], lstm["control"])
assert all(k["motion_effect"] == 0.0 for k in vae["kinds"].values()), vae["kinds"]
k = lstm["kinds"]
for kind in ("none", "static_objects", "vegetation"):
    assert k[kind]["motion_effect"] == 0.0, (kind, k[kind])
assert k["dynamic_people"]["motion_effect"] < -0.005, k["dynamic_people"]
PY
expect rooms-frozen-and-control 2 "--frozen-control: one control at a time, not beside --control" -- \
  "$memory" rooms --model "$shipped" --frozen-control --control eight_rooms_still --clips 1
# The camera of a drive: the paper code's robot (30 Hz, 0.15 m up, tilted 0.174 rad down, a 4:3 sensor
# squashed into the square), named in the manifest wherever the drive's clips are.
expect train-paper-camera 0 "2 steps" -- "$train" --model convlstm --max-steps 2 --eval-every 1 --held-out 2 --camera-hz 30 --camera-height 0.15 \
  --camera-pitch 0.174 --camera-aspect 1.3333 --out "$work/cam.pt"
/usr/bin/python3 - "$work/cam.pt.json" <<'PY' && echo "ok   the manifest names the drive's camera" || fail "camera in the manifest"
import json, sys
m = json.load(open(sys.argv[1]))
camera = "camera 30 Hz, 0.15 m high, pitched 0.174 rad, sensor aspect 1.333"
assert m["training_world"] == "eight_rooms_empty, " + camera, m["training_world"]
assert m["novelty_threshold"]["clips"] == "eight_rooms_empty drive seed 1000, " + camera, m["novelty_threshold"]
PY
expect threshold-camera 0 "over 4 clips of eight_rooms_empty drive seed 1000, camera 30 Hz, 0.1 m high, pitched 0 rad, sensor aspect square" -- \
  "$memory" threshold --model "$shipped" --camera-hz 30 --clips 4
expect train-camera-and-video 2 "--camera-pitch: a simulated drive's camera, not with --video or --mcap" -- \
  "$train" --video /usr/share/doc/opencv-doc/examples/data/vtest.avi --camera-pitch 0.1 --out "$work/y.pt"
expect rooms-camera-rate 2 "--camera-hz: Value 0 not in range 1.000000 to 100.000000" -- "$memory" rooms --model "$shipped" --camera-hz 0 --clips 1

expect rooms-control-other-rooms 2 "--control: eight_rooms_empty does not have eight_rooms's rooms (ids and kinds, in order)" -- \
  "$memory" rooms --model "$shipped" --control eight_rooms_empty --clips 1
expect rooms-lagged-lag 2 "--lag: scored_frame + lag_frames must be below window_frames (4 + 11 frames back do not fit a window of 15)" -- \
  "$memory" rooms --model "$shipped" --score lagged --lag 11 --clips 1
expect rooms-bad-model 2 "checkpoint '$work/none.pt': cannot be read" -- "$memory" rooms --model "$work/none.pt" --score lagged --clips 1
expect threshold-bad-model 2 "checkpoint '$work/none.pt': cannot be read" -- "$memory" threshold --model "$work/none.pt" --score lagged
expect rooms-lagged-vae 2 "--scored-frame: must be below the model's clip of 1 frames (0: the newest), is 4" -- \
  "$memory" rooms --model "$shipped_vae" --score lagged --lag 3 --clips 1
expect threshold-lagged 0 "score lagged (window 15, lag 3, scored frame 0, aligned up to 12 px, oldest_first) -> threshold" -- \
  "$memory" threshold --model "$shipped" --score lagged --lag 3 --scored-frame 0 --align 12 --clips 4
# The shipped VAE (one frame at a time) sees the static anomalies: leaves and objects score below plain rooms.
"$memory" rooms --model "$shipped_vae" --clips 5 --json >"$work/rooms_vae.json" 2>&1 || fail "rooms with the shipped VAE"
/usr/bin/python3 - "$work/rooms_vae.json" <<'PY' && echo "ok   shipped VAE: static anomalies below plain rooms" || fail "shipped VAE per-kind SSIM"
import json, sys
kinds = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])["kinds"]
print({k: round(v["mean"], 3) for k, v in kinds.items()})
assert kinds["vegetation"]["mean"] < kinds["none"]["mean"] and kinds["static_objects"]["mean"] < kinds["none"]["mean"], kinds
PY
expect eval-few-frames 2 "5 frames, a clip needs 10" -- "$memory" eval --model "$work/c.pt" --frames "$work/few" --csv "$work/x.csv"
expect eval-no-video 2 "--video: no such file '$work/none.mp4'" -- "$memory" eval --model "$work/c.pt" --video "$work/none.mp4" --csv "$work/x.csv"
expect eval-both-inputs 2 "exactly one of --video, --frames and --mcap" -- "$memory" eval --model "$work/c.pt" --video a.mp4 --frames "$work/frames" --csv "$work/x.csv"
expect eval-vae-checkpoint 2 "a vae model, not a convlstm" -- "$memory" eval --model "$work/v.pt" --frames "$work/frames" --csv "$work/x.csv"
cp "$work/c.pt" "$work/t.pt"
cp "$work/c.pt.json" "$work/t.pt.json"
truncate -s 1000 "$work/t.pt"
expect eval-truncated 2 "sha256 does not match" -- "$memory" eval --model "$work/t.pt" --frames "$work/frames" --csv "$work/x.csv"
cp "$work/c.pt" "$work/n.pt"
expect eval-no-manifest 2 "manifest" -- "$memory" eval --model "$work/n.pt" --frames "$work/frames" --csv "$work/x.csv"

# Real footage (opencv-doc's example videos, as the paper trained on its robot's video): a short training run
# on a video's frames A:B holds their last 15% out, and says so in the manifest; eval takes a range of frames.
videos=/usr/share/doc/opencv-doc/examples/data
expect train-video 0 "held out video vtest.avi frames 102:120" -- "$train" --video "$videos/vtest.avi" --frames 0:120 --max-steps 4 --eval-every 2 --held-out 4 --out "$work/real.pt"
/usr/bin/python3 - "$work/real.pt.json" <<'PY' && echo "ok   a footage checkpoint's manifest names the frames" || fail "footage manifest"
import json, sys
m = json.load(open(sys.argv[1]))
assert m["training_world"] == "video vtest.avi frames 0:102" and m["steps"] == 4, m
assert m["novelty_threshold"]["clips"] == "video vtest.avi frames 102:120", m["novelty_threshold"]
PY
expect train-video-missing 2 "--video: no such file '$work/none.avi'" -- "$train" --video "$work/none.avi" --out "$work/y.pt"
# A file that is not a video: one message of ours, none of FFmpeg's or GStreamer's before it.
echo "not a video" >"$work/text.mp4"
"$memory" eval --model "$shipped" --video "$work/text.mp4" --csv "$work/text.csv" >"$work/text.out" 2>&1
rc=$?
[ "$rc" = 2 ] && [ "$(cat "$work/text.out")" = "vemx-memory: --video: '$work/text.mp4' is not a video FFmpeg can read
Run with --help for usage." ] && echo "ok   eval-not-a-video: our message alone" || { fail "eval-not-a-video: exit $rc, output:"; sed 's/^/    /' "$work/text.out"; }
expect train-video-range 2 "--frames: 5:3 is not a range of the 795 frames" -- "$train" --video "$videos/vtest.avi" --frames 5:3 --out "$work/y.pt"
expect train-video-short 2 "--frames: 12 frames, too few to train on and hold 10 out (at least 20)" -- "$train" --video "$videos/vtest.avi" --frames 0:12 --out "$work/y.pt"
expect train-video-and-world 2 "--world: a simulated drive, not with --video or --mcap" -- "$train" --video "$videos/vtest.avi" --world eight_rooms --out "$work/y.pt"
expect train-frames-without-video 2 "--frames: only with --video or --mcap" -- "$train" --frames 0:100 --out "$work/y.pt"
expect eval-range 0 "86 windows of 95 frames" -- "$memory" eval --model "$work/c.pt" --video "$videos/vtest.avi" --range 700: --csv "$work/range.csv"
sed -n 2p "$work/range.csv" | grep -q "^0,700,709," && echo "ok   eval --range numbers frames as the video does" || fail "eval --range numbering"
expect eval-bad-range 2 "--range: 'x' is not A:B" -- "$memory" eval --model "$work/c.pt" --video "$videos/vtest.avi" --range x --csv "$work/x.csv"
expect eval-topic-without-mcap 2 "--topic: only with --mcap" -- "$memory" eval --model "$work/c.pt" --video "$videos/vtest.avi" --topic /camera --csv "$work/x.csv"
expect eval-mcap-not-mcap 2 "--mcap: .*not an MCAP file" -- "$memory" eval --model "$work/c.pt" --mcap "$work/c.pt.json" --csv "$work/x.csv"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
