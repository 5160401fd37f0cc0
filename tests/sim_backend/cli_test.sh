#!/usr/bin/env bash
# vemx-sim as a person uses it: each tool writes what it says, bad input gets a usage message and exit code 2.
set -u
sim="$1"
. "$(dirname "$0")/../support/cli_test_lib.sh"

is_png() { head -c 8 "$1" | od -An -tx1 | tr -d ' \n' | grep -q '^89504e470d0a1a0a$'; }
check_png() {
  if [ -f "$1" ] && is_png "$1"; then echo "ok   $1 is a PNG"; else fail "$1 is not a PNG"; fi
}

expect render 0 "wrote .*128x128 grey.*room north_east" -- "$sim" render --world eight_rooms --pose 2,5.5,1.57 --size 128 --out "$work/frame.png"
check_png "$work/frame.png"
expect render-rgb 0 "64x64 RGB" -- "$sim" render --world eight_rooms --pose 0,0,0 --rgb --out "$work/rgb.png"
expect map 0 "8 rooms, 5 actors" -- "$sim" map --world eight_rooms --out "$work/map.png"
check_png "$work/map.png"
expect drive 0 "drove 20 s in eight_rooms" -- "$sim" drive --world eight_rooms --seed 3 --seconds 20 --out "$work/drive"
check_png "$work/drive/strip.png"
check_png "$work/drive/trace.png"
grep -q '"sim_time_s": 20' "$work/drive/drive.json" && echo "ok   drive.json" || fail "drive.json"

# A world file given by path works like a shipped name.
square_world "$work/tiny.yaml" tiny 1 0.5 0.8
expect world-file 0 "tiny: 0 rooms" -- "$sim" map --world "$work/tiny.yaml" --out "$work/tiny.png"

# Bad input: usage errors and refused worlds exit 2 with the reason.
expect bad-pose 2 "pose: expected X,Y,YAW" -- "$sim" render --world eight_rooms --pose 1,2 --out "$work/x.png"
expect bad-pose-text 2 "pose: expected X,Y,YAW" -- "$sim" render --world eight_rooms --pose a,b,c --out "$work/x.png"
expect bad-pose-trailing 2 "pose: expected X,Y,YAW" -- "$sim" render --world eight_rooms --pose 1,2,3,4 --out "$work/x.png"
# The paper code's camera: tilted down, the frame differs from the level one.
expect render-pitched 0 "64x64 grey" -- "$sim" render --world eight_rooms --pose 0,0,1.57 --camera-pitch 0.174 --camera-height 0.15 --camera-aspect 1.3333 \
  --out "$work/pitched.png"
expect render-level 0 "64x64 grey" -- "$sim" render --world eight_rooms --pose 0,0,1.57 --out "$work/level.png"
cmp -s "$work/pitched.png" "$work/level.png" && fail "a pitched camera rendered the level frame" || echo "ok   the pitched frame is another"
expect bad-pitch 2 "--camera-pitch: Value 2 not in range" -- "$sim" render --world eight_rooms --pose 0,0,0 --camera-pitch 2 --out "$work/x.png"
expect bad-size 2 "size" -- "$sim" render --world eight_rooms --pose 0,0,0 --size 0 --out "$work/x.png"
expect bad-size-text 2 "size" -- "$sim" render --world eight_rooms --pose 0,0,0 --size big --out "$work/x.png"
expect no-subcommand 2 "help" -- "$sim"
expect unknown-world 2 "no shipped world of that name" -- "$sim" map --world atlantis --out "$work/x.png"
sed 's/to: \[1, 1\]}/to: [1, 1], height_m: -1}/' "$work/tiny.yaml" >"$work/bad.yaml"
expect bad-world 2 "bad.yaml:6: field 'height_m': must be positive" -- "$sim" map --world "$work/bad.yaml" --out "$work/x.png"
expect bad-seconds 2 "seconds" -- "$sim" drive --world eight_rooms --seconds -3 --out "$work/d"
expect bad-seed 2 "seed" -- "$sim" drive --world eight_rooms --seed -1 --out "$work/d"
[ ! -e "$work/x.png" ] && echo "ok   nothing written on refusal" || fail "a refused command wrote output"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
