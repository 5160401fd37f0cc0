#!/usr/bin/env python3
"""The cost of recording a trial: the wall time of the same vemx-explore trial with and without --record,
taken in turns (A B, then B A, ...) so that the machine's noise falls on both alike, and the recording's size
per minute of robot time. Prints one JSON object.

  bench/recording_bench.py --explore build/bin/vemx-explore [--condition lstm-inference] [--minutes 12]
                           [--seed 1] [--pairs 2]
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time


def run(explore, condition, minutes, seed, out, record):
    command = [explore, "--world", "eight_rooms", "--condition", condition, "--seed", str(seed), "--minutes", str(minutes), "--out", out]
    if record:
        command += ["--record", record]
    start = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.monotonic() - start
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)}: exit {done.returncode}\n{done.stdout}\n{done.stderr}")
    trial_wall = float(re.search(r"wall ([0-9.]+) s", done.stdout).group(1))  # the trial's own, from its summary
    return wall, trial_wall


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--explore", required=True, help="the vemx-explore executable")
    parser.add_argument("--condition", default="lstm-inference")
    parser.add_argument("--minutes", type=float, default=12.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--pairs", type=int, default=2, help="runs of each, in turns")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as work:
        plain, recorded, sizes = [], [], []
        for i in range(args.pairs):
            # ABBA: which of the two goes first alternates, so that a drift of the machine's speed falls on both.
            for record in ([False, True] if i % 2 == 0 else [True, False]):
                if record:
                    mcap = os.path.join(work, f"r{i}.mcap")
                    recorded.append(run(args.explore, args.condition, args.minutes, args.seed, os.path.join(work, f"r{i}"), mcap))
                    sizes.append(os.path.getsize(mcap))
                else:
                    plain.append(run(args.explore, args.condition, args.minutes, args.seed, os.path.join(work, f"p{i}"), None))
    median = lambda runs, k: statistics.median(r[k] for r in runs)
    out = {
        "condition": args.condition,
        "minutes": args.minutes,
        "seed": args.seed,
        "pairs": args.pairs,
        "process_wall_s": {"plain": [round(r[0], 2) for r in plain], "recorded": [round(r[0], 2) for r in recorded]},
        "trial_wall_s": {"plain": [r[1] for r in plain], "recorded": [r[1] for r in recorded]},
        "recording_overhead": round(median(recorded, 1) / median(plain, 1) - 1.0, 4),  # of the median trial wall times
        "recording_bytes": sizes,
        "recording_mb_per_robot_minute": round(statistics.median(sizes) / 1e6 / args.minutes, 3),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
