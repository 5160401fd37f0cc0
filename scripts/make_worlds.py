#!/usr/bin/env python3
"""Writes the shipped worlds (sim_backend/worlds/*.yaml) from one description of the paper's map.

The map: a central hall of 10 x 10 m (a 4 x 4 grid of 2.5 m cells, where the robot starts) with two rooms
of 5 x 7 m on each side, eight in all, each entered through a 2 m doorway from the hall. At the paper's
0.11 m/s the frontier explorer explores two to four rooms in 12 minutes (measured over seeds 1-10 with
vemx-explore). The doorways are 2 m so that the camera sees into a room from the hall, as the paper's robot
did ("the SSIM value decreases as the robot looks into the room"): through 1 m doorways the 64 x 64 camera saw
too little of a room from the hall for its SSIM to tell anomalous rooms from plain ones before the robot
chose one (measured on seeds 101-110). The worlds differ only in what the rooms hold. Re-run after editing:
python3 scripts/make_worlds.py (VEMX_HALL, VEMX_ROOM_D and VEMX_DOOR override the sizes, VEMX_WORLDS_OUT the
folder).
"""
import math
import pathlib

import os
HALL = float(os.environ.get("VEMX_HALL", 5.0))  # half-width of the hall; two rooms per side span it
ROOM_W, ROOM_D = HALL, float(os.environ.get("VEMX_ROOM_D", 7.0))
DOOR = float(os.environ.get("VEMX_DOOR", 2.0))  # doorway width
OUT = pathlib.Path(os.environ.get("VEMX_WORLDS_OUT", pathlib.Path(__file__).resolve().parent.parent / "sim_backend" / "worlds"))

# Rooms counter-clockwise around the ring; adjacent rooms alternate anomalous / plain.
RING = ["north_east", "north_west", "west_north", "west_south", "south_west", "south_east", "east_south", "east_north"]

SURFACES = """\
surfaces:
  - {name: wall, shade: 0.78}
  - {name: floor, shade: 0.5}
  - {name: bark, color: [0.45, 0.32, 0.18], texture: bark, texture_scale_m: 0.3}
  - {name: leaves, color: [0.3, 0.62, 0.22], texture: leaves, texture_scale_m: 0.45}
  - {name: crate, color: [0.72, 0.52, 0.3], texture: checker, texture_scale_m: 0.3}
  - {name: stripes_blue, color: [0.3, 0.42, 0.85], texture: stripes, texture_scale_m: 0.25}
  - {name: dots_red, color: [0.85, 0.3, 0.28], texture: dots, texture_scale_m: 0.3}
  - {name: checker_grey, color: [0.9, 0.9, 0.9], texture: checker, texture_scale_m: 0.2}
  - {name: clothes_a, color: [0.8, 0.25, 0.25], texture: stripes, texture_scale_m: 0.2}
  - {name: clothes_b, color: [0.25, 0.45, 0.8], texture: checker, texture_scale_m: 0.15}
  - {name: trousers, shade: 0.22}
  - {name: skin, color: [0.86, 0.68, 0.56]}
  - {name: screen_frame, shade: 0.08}
  - {name: noise_tv, color: [1.0, 1.0, 1.0], texture: noise, texture_scale_m: 1.0}
"""


def rotation(quarter):
    """Rotation by quarter * 90 degrees counter-clockwise."""
    a = quarter * math.pi / 2
    c, s = round(math.cos(a)), round(math.sin(a))
    return lambda p: (c * p[0] - s * p[1], s * p[0] + c * p[1])


def fmt(v):
    v = round(v, 4) + 0.0
    return f"{v:g}"


def pt(p):
    return f"[{fmt(p[0])}, {fmt(p[1])}]"


# Room contents in the room's own frame: u along the hall wall (0..4 m), w into the room (0..5 m);
# the doorway (2 m of the 5 m wall) spans u in [1.2, 2.8] at w = 0, and nothing stands in front of it.
def contents(kind):
    objects, actors = [], []
    if kind == "vegetation":
        for u, w, h in [(0.8, 2.2, 1.5), (3.2, 2.0, 1.3), (1.0, 4.0, 1.6), (2.6, 3.6, 1.4), (3.4, 4.4, 1.5),
                        (0.5, 3.1, 1.7), (2.0, 2.7, 1.2), (3.6, 3.1, 1.4), (1.8, 4.5, 1.3)]:
            objects.append(("tree", (u, w), 0.0, {"height_m": h, "crown_m": 0.9}))
        for u, w in [(0.6, 1.0), (3.5, 0.9), (1.2, 1.7), (2.9, 1.3), (2.4, 4.6)]:
            objects.append(("bush", (u, w), 0.3, {"size_m": 0.5}))
    elif kind == "static_objects":
        objects += [
            ("box", (0.7, 1.2), 0.2, {"size_m": [0.5, 0.5, 0.6], "surface": "crate"}),
            ("cylinder", (3.3, 1.5), 0.0, {"diameter_m": 0.4, "height_m": 0.8, "surface": "stripes_blue"}),
            ("box", (1.0, 3.2), 0.5, {"size_m": [0.8, 0.4, 0.5], "surface": "dots_red"}),
            ("box", (2.9, 3.0), 0.0, {"size_m": [0.4, 0.4, 1.0], "surface": "checker_grey"}),
            ("cylinder", (2.0, 4.3), 0.0, {"diameter_m": 0.6, "height_m": 0.5, "surface": "dots_red"}),
            ("box", (3.4, 4.4), 1.0, {"size_m": [0.5, 0.7, 0.4], "surface": "stripes_blue"}),
            ("box", (0.6, 4.4), 0.3, {"size_m": [0.6, 0.6, 0.9], "surface": "crate"}),
        ]
    elif kind in ("dynamic_people", "multi_dynamic"):
        actors.append(("person", [(0.8, 1.6), (3.2, 1.6), (3.2, 4.2), (0.8, 4.2)],
                       {"surface": "clothes_a", "speed_mps": 0.45, "pause_s": 0.5, "loop": "true"}))
        if kind == "dynamic_people":
            actors.append(("person", [(1.2, 3.0), (3.0, 3.3)],
                           {"surface": "clothes_b", "speed_mps": 0.35, "pause_s": 1.5, "loop": "false"}))
    if kind in ("dynamic_objects", "multi_dynamic"):
        actors.append(("box", [(0.7, 2.6), (3.3, 2.6)],
                       {"size_m": [0.5, 0.5, 0.6], "surface": "crate", "speed_mps": 0.3, "pause_s": 0.5, "loop": "false"}))
        actors.append(("cylinder", [(1.0, 4.0)],
                       {"diameter_m": 0.5, "height_m": 0.9, "surface": "stripes_blue", "spin_radps": 1.5}))
        if kind == "dynamic_objects":
            actors.append(("box", [(2.4, 3.7), (3.3, 4.3)],
                           {"size_m": [0.4, 0.4, 0.8], "surface": "dots_red", "speed_mps": 0.2, "spin_radps": 0.8,
                            "loop": "false"}))
    if kind == "noisy_tv":
        objects.append(("screen", (2.0, 5.0 - 0.12 * 5.0 / ROOM_D), -math.pi / 2,
                        {"width_m": 1.4, "height_m": 0.9, "elevation_m": 0.2, "surface": "noise_tv"}))
    return objects, actors


def value(v):
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return fmt(v)
    return str(v)


# What moves an actor: left out of a still world's actors, with their paths cut to the first waypoint.
MOTION_FIELDS = ("speed_mps", "pause_s", "loop", "spin_radps")


def world(name, kinds, description, still=False):
    walls, rooms, objects, actors = [], [], [], []
    # The north side, rotated onto the other three; rooms in RING order (two per side, east one first).
    side_rooms = [(0.0, 1), (-ROOM_W, 0)]  # (u origin in x, index within the side in ring order)
    for quarter in range(4):
        rot = rotation(quarter)
        y0, y1 = HALL, HALL + ROOM_D
        doors = [(-ROOM_W + (ROOM_W - DOOR) / 2, -ROOM_W + (ROOM_W + DOOR) / 2), ((ROOM_W - DOOR) / 2, (ROOM_W + DOOR) / 2)]
        # hall wall with two doorways, the divider, the back wall and the two outer side walls
        xs = [-HALL, doors[0][0], doors[0][1], doors[1][0], doors[1][1], HALL]
        side_walls = [((a, y0), (b, y0)) for a, b in zip(xs[0::2], xs[1::2])]
        side_walls += [((0.0, y0), (0.0, y1)), ((-HALL, y1), (HALL, y1)), ((-HALL, y0), (-HALL, y1)), ((HALL, y0), (HALL, y1))]
        walls += [(rot(a), rot(b)) for a, b in side_walls]
        for u0, k in side_rooms:
            ring_index = 2 * quarter + (0 if k == 1 else 1)
            room_id, kind = RING[ring_index], kinds[ring_index]
            poly = [(u0, y0), (u0 + ROOM_W, y0), (u0 + ROOM_W, y1), (u0, y1), (u0, y0)]
            door = doors[1] if u0 == 0.0 else doors[0]
            rooms.append((room_id, kind, [rot(p) for p in poly], (rot((door[0], y0)), rot((door[1], y0)))))
            # contents are laid out for a 4 x 5 m room and stretched to the room's size
            local = lambda u, w, u0=u0: rot((u0 + u * ROOM_W / 4.0, y0 + w * ROOM_D / 5.0))
            objs, acts = contents(kind)
            for shape, (u, w), yaw, fields in objs:
                objects.append((shape, local(u, w), yaw + quarter * math.pi / 2, fields))
            for i, (shape, path, fields) in enumerate(acts):
                if still:
                    path, fields = path[:1], {k: v for k, v in fields.items() if k not in MOTION_FIELDS}
                actors.append((f"{room_id}_{shape}_{i + 1}", shape, [local(u, w) for u, w in path], fields))

    lines = [f"# {description}", "# Generated by scripts/make_worlds.py; edit that script, not this file.",
             f"name: {name}", "floor_surface: floor", "sky: [0.55, 0.6, 0.65]",
             "wall_defaults: {height_m: 1.5, thickness_m: 0.1, surface: wall}", SURFACES.rstrip(), "walls:"]
    for a, b in walls:
        lines.append(f"  - {{from: {pt(a)}, to: {pt(b)}}}")
    lines.append("rooms:")
    for room_id, kind, poly, door in rooms:
        lines.append(f"  - id: {room_id}")
        lines.append(f"    kind: {kind}")
        lines.append("    polygon: [" + ", ".join(pt(p) for p in poly) + "]")
        lines.append(f"    doorway: [{pt(door[0])}, {pt(door[1])}]")
    lines.append("objects:" if objects else "objects: []")
    for shape, c, yaw, fields in objects:
        extra = "".join(f", {k}: {value(v)}" for k, v in fields.items())
        lines.append(f"  - {{kind: {shape}, center: {pt(c)}, yaw_rad: {fmt(yaw)}{extra}}}")
    lines.append("actors:" if actors else "actors: []")
    for actor_name, shape, path, fields in actors:
        extra = "".join(f", {k}: {value(v)}" for k, v in fields.items())
        lines.append(f"  - {{name: {actor_name}, kind: {shape}, path: [{', '.join(pt(p) for p in path)}]{extra}}}")
    s = HALL - 0.5
    lines.append(f"spawn: [{pt((-s, -s))}, {pt((s, -s))}, {pt((s, s))}, {pt((-s, s))}, {pt((-s, -s))}]")
    (OUT / f"{name}.yaml").write_text("\n".join(lines) + "\n")


PAPER = ["vegetation", "none", "dynamic_people", "none", "static_objects", "none", "dynamic_objects", "none"]
world("eight_rooms", PAPER,
      "The paper's map: eight rooms around a central hall, every other room anomalous (trees, moving people, "
      "random static objects, moving objects).")
world("eight_rooms_still", PAPER,
      "The paper's map with every person and object held still at its first waypoint: the control for motion "
      "(the same rooms, anomalies and actors as eight_rooms; only nothing moves).", still=True)
world("eight_rooms_empty", ["none"] * 8,
      "The paper's map with no anomalies: every room plain and featureless (for training the baseline memory).")
world("noisy_tv", ["noisy_tv", "none", "multi_dynamic", "none", "static_objects", "none", "vegetation", "none"],
      "The paper's map with a noisy TV (a screen of seeded random noise every frame) and several dynamic actors.")
