#!/usr/bin/env bash
# The maps a trial and vemx-sim write, read back by an independent reader (numpy, PyYAML) the way Nav2's
# map_server reads them: map.pgm parsed from its own header, map.yaml's fields, the cells against what the
# trial measured, and map.png's size against the grid it was drawn from.
set -u
explore="$1"
sim="$2"
world_file="$3"  # eight_rooms.yaml, the shipped world's file
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/../support/expect.sh"

# Reads a PGM (P5, 8 bit) with its YAML and prints nothing; imported by the checks below.
cat >"$work/nav2.py" <<'PY'
import struct
import numpy as np
import yaml

def read_pgm(path):
    data = open(path, "rb").read()
    fields, pos = [], 0
    while len(fields) < 4:  # magic, width, height, maxval; '#' starts a comment to the end of its line
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end].decode())
        pos = end
    pos += 1  # the single whitespace byte after maxval
    assert fields[0] == "P5" and fields[3] == "255", fields
    w, h = int(fields[1]), int(fields[2])
    cells = np.frombuffer(data, dtype=np.uint8, count=w * h, offset=pos)
    assert len(data) == pos + w * h, (len(data), pos, w, h)
    return cells.reshape(h, w)

def load(yaml_path):
    meta = yaml.safe_load(open(yaml_path))
    assert set(meta) == {"image", "mode", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}, meta
    assert meta["mode"] == "trinary" and meta["negate"] == 0, meta
    assert meta["occupied_thresh"] == 0.65 and meta["free_thresh"] == 0.196, meta
    assert len(meta["origin"]) == 3 and meta["origin"][2] == 0, meta
    import os
    img = read_pgm(os.path.join(os.path.dirname(yaml_path), meta["image"]))
    # nav2_map_server's trinary rule, rows flipped so that grid[y][x] is cell (x, y) from the lower left.
    occ = (255.0 - img.astype(float)) / 255.0
    grid = np.where(occ > meta["occupied_thresh"], 100, np.where(occ < meta["free_thresh"], 0, -1))[::-1]
    return meta, img, grid

def cell(meta, x, y):
    r = meta["resolution"]
    return int((y - meta["origin"][1]) // r), int((x - meta["origin"][0]) // r)

def png_size(path):
    head = open(path, "rb").read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])
PY

expect trial 0 "frontier seed 5: 0.5 min" -- "$explore" --condition frontier --seed 5 --minutes 0.5 --out "$work/trial"
/usr/bin/python3 - "$work" "$world_file" <<'PY' && echo "ok   map.pgm and map.yaml read back as the trial's grid" || fail "the trial's map.pgm / map.yaml"
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import yaml
from nav2 import load, cell, png_size
meta, img, grid = load(sys.argv[1] + "/trial/map.yaml")
report = json.load(open(sys.argv[1] + "/trial/report.json"))
assert meta["image"] == "map.pgm" and meta["resolution"] == 0.05, meta
# Only map_saver's three values, each present.
assert set(np.unique(img).tolist()) == {0, 205, 254}, np.unique(img)
# The free cells are the coverage the trial reported (its final grid's free area).
free = int((grid == 0).sum())
assert abs(free * 0.05 ** 2 - report["summary"]["coverage_m2"]) < 1e-6, (free, report["summary"]["coverage_m2"])
# The origin is a cell corner of the grid (the OctoMap's keys are multiples of the resolution).
for o in meta["origin"][:2]:
    assert abs(o / 0.05 - round(o / 0.05)) < 1e-6, meta["origin"]
# Where the robot started is free; every occupied cell lies on a wall of the world (within half a cell's diagonal).
start = report["summary"]["start_pose"]
assert grid[cell(meta, start["x"], start["y"])] == 0
walls = [(np.array(w["from"], float), np.array(w["to"], float)) for w in yaml.safe_load(open(sys.argv[2]))["walls"]]
rows, cols = np.nonzero(grid == 100)
assert len(rows) > 20, len(rows)
for r, c in zip(rows, cols):
    p = np.array([meta["origin"][0] + (c + 0.5) * 0.05, meta["origin"][1] + (r + 0.5) * 0.05])
    near = min(np.linalg.norm(p - a - np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1) * (b - a)) for a, b in walls)
    assert near < 0.036, (p, near)
h, w = grid.shape
# map.png is the grid at 2 pixels a cell inside the figure's margins (72 + 16 + 260 + 12 wide, 40 + 56 tall).
pw, ph = png_size(sys.argv[1] + "/trial/map.png")
assert pw == 2 * w + 360 and ph == max(2 * h, 316) + 96, (pw, ph, w, h)
PY

expect sim-map 0 "wrote .*world.pgm and .*world.yaml (502x502 cells of 0.05 m, origin -12.55,-12.55)" -- \
  "$sim" map --world eight_rooms --out "$work/world.png" --pgm "$work/world.pgm"
/usr/bin/python3 - "$work" <<'PY' && echo "ok   vemx-sim map --pgm: walls occupied, the building free, outside unknown" || fail "vemx-sim map --pgm"
import sys
sys.path.insert(0, sys.argv[1])
from nav2 import load, cell, png_size
meta, img, grid = load(sys.argv[1] + "/world.yaml")
assert meta["image"] == "world.pgm" and meta["resolution"] == 0.05 and meta["origin"] == [-12.55, -12.55, 0], meta
assert grid.shape == (502, 502), grid.shape
assert grid[cell(meta, 0.0, 0.0)] == 0          # the hall's centre, where the robot spawns
assert grid[cell(meta, 0.01, 5.01)] == 100      # the hall's north wall
assert grid[cell(meta, 2.5, 5.5)] == 0          # inside the north-east room, reached through its doorway
assert grid[cell(meta, -12.4, -12.4)] == -1     # outside the building
assert img[0, 0] == 205 and img[501 - cell(meta, 0.0, 0.0)[0], cell(meta, 0.0, 0.0)[1]] == 254
# The world's picture: its walls' 24.1 x 24.1 m and 0.5 m around them at 40 px/m, inside the figure's margins.
assert png_size(sys.argv[1] + "/world.png") == (1004 + 360, 1004 + 96), png_size(sys.argv[1] + "/world.png")
PY
expect sim-map-coarse 0 "251x251 cells of 0.1 m" -- "$sim" map --world eight_rooms --out "$work/coarse.png" --pgm "$work/coarse.pgm" --resolution 0.1
expect sim-map-not-pgm 2 "--pgm: expected a file name ending in .pgm (its YAML is written beside it), got 'x.png'" -- \
  "$sim" map --world eight_rooms --out "$work/refused.png" --pgm x.png
[ ! -e "$work/refused.png" ] && echo "ok   nothing written on refusal" || fail "a refused map wrote its PNG"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
