#!/usr/bin/env bash
# vemx-memory eval --plot: the x axis is ticked and labelled, in windows for frames and in the log time t_s for
# a bag, read back from the PNG (PIL) where the labels must be: below the axis, under the first and the last
# window.
set -u
memory="$1"
sim="$2"
explore="$3"
shipped="$4"
. "$(dirname "$0")/../support/cli_test_lib.sh"

# Prints the columns of dark pixels in the band of tick labels under the axis (900 x 380 image, the plot's
# frame from x 60 to 870, its bottom at y 320), grouped into runs: one run per label.
cat >"$work/ticks.py" <<'PY'
import sys
from PIL import Image
im = Image.open(sys.argv[1]).convert("L")
assert im.size == (900, 380), im.size
dark = [x for x in range(im.size[0]) if any(im.getpixel((x, y)) < 128 for y in range(328, 346))]
runs = []
for x in dark:
    if runs and x - runs[-1][1] <= 12:
        runs[-1][1] = x
    else:
        runs.append([x, x])
print(" ".join(f"{a}-{b}" for a, b in runs))
PY

mkdir -p "$work/frames"
for i in $(seq 0 11); do
  yaw=$(/usr/bin/python3 -c "print(3.14159 - 0.02 * $i)")
  "$sim" render --world eight_rooms --pose "-5.6,2.5,$yaw" --out "$work/frames/f$(printf %02d "$i").png" >/dev/null
done
expect eval-frames 0 "3 windows of 12 frames" -- "$memory" eval --model "$shipped" --frames "$work/frames" --csv "$work/f.csv" --plot "$work/f.png"
runs=$(/usr/bin/python3 "$work/ticks.py" "$work/f.png")
# Windows 0, 1, 2 at x 60, 465, 870: a label centred under each.
/usr/bin/python3 - "$runs" <<'PY' && echo "ok   frames: ticks 0, 1, 2 under windows 0, 1, 2 ($runs)" || fail "frames: tick labels ($runs)"
import sys
runs = [tuple(map(int, r.split("-"))) for r in sys.argv[1].split()]
assert len(runs) == 3, runs
for (a, b), centre in zip(runs, (60, 465, 870)):
    assert a <= centre + 2 and b >= centre - 2 and b - a < 20, (a, b, centre)
PY

expect record 0 "recorded" -- "$explore" --condition lstm-inference --seed 2 --minutes 0.2 --set memory.score_every_ticks=5 --record "$work/trial.mcap" --out "$work/trial"
expect eval-mcap 0 "windows of" -- "$memory" eval --model "$shipped" --mcap "$work/trial.mcap" --csv "$work/m.csv" --plot "$work/m.png"
runs=$(/usr/bin/python3 "$work/ticks.py" "$work/m.png")
# The bag's frames carry robot time: ticks at multiples of the round step (1, 2 or 5 times a power of ten, at
# least 80 pixels apart) between the first window's t_s (x 60) and the last's (x 870).
/usr/bin/python3 - "$runs" "$work/m.csv" <<'PY' && echo "ok   mcap: ticks in t_s ($runs)" || fail "mcap: tick labels ($runs)"
import csv, math, sys
runs = [tuple(map(int, r.split("-"))) for r in sys.argv[1].split()]
rows = list(csv.DictReader(open(sys.argv[2])))
t0, t1 = float(rows[0]["t_s"]), float(rows[-1]["t_s"])
assert t1 - t0 > 5, (t0, t1)
min_step = (t1 - t0) * 80 / 810
decade = 10 ** math.floor(math.log10(min_step))
step = min(m * decade for m in (1, 2, 5, 10) if m * decade >= min_step)
ticks = [k * step for k in range(math.ceil(t0 / step - 1e-9), math.floor(t1 / step + 1e-9) + 1)]
centres = [60 + (t - t0) / (t1 - t0) * 810 for t in ticks]
assert len(runs) == len(ticks), (runs, ticks)
for (a, b), c in zip(runs, centres):
    assert a <= c + 2 and b >= c - 2 and b - a < 40, (a, b, c)
PY

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
