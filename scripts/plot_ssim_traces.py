#!/usr/bin/python3
"""SSIM traces of `vemx-memory eval` CSVs in one figure (matplotlib): each CSV a line over its windows.

  scripts/plot_ssim_traces.py --out FIG.png [--title TEXT] CSV=LABEL[@STYLE] ...

STYLE is a matplotlib line style ("-", "--", ":"). The x axis is each window's position in its own input
(0 its first window), so inputs of different lengths share the axis; the legend gives each line's mean.
The format follows --out's extension (.png, .pdf, .svg). It runs on the system's interpreter,
/usr/bin/python3, which has Debian's python3-matplotlib (a pyenv or conda python3 may have none).
"""
import os
import argparse
import csv
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_ssim(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "ssim" not in rows[0]:
        sys.exit(f"{path}: not a vemx-memory eval CSV (no ssim column)")
    return [float(r["ssim"]) for r in rows]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--title", default="SSIM of each 10-frame window")
    parser.add_argument("series", nargs="+", help="CSV=LABEL[@STYLE]")
    args = parser.parse_args()
    for spec in args.series:
        path, _, label = spec.partition("=")
        if not label:
            parser.error(f"'{spec}' is not CSV=LABEL")
        if not os.path.isfile(path):
            parser.error(f"{path}: no such file")
    fig, ax = plt.subplots(figsize=(9, 5.2), layout="constrained")
    for spec in args.series:
        path, _, label = spec.partition("=")
        label, _, style = label.rpartition("@") if "@" in label else (label, "", "")
        values = read_ssim(path)
        ax.plot(range(len(values)), values, style or "-", linewidth=1.4, label=f"{label} (mean {statistics.mean(values):.3f})")
    ax.set_xlabel("window (10 frames; its position in its video)")
    ax.set_ylabel("SSIM of the reconstruction")
    ax.set_ylim(0.0, 1.0)
    ax.grid(True, alpha=0.3)
    ax.set_title(args.title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, frameon=False)  # below the axes: never over a line
    fig.savefig(args.out, dpi=130)


if __name__ == "__main__":
    main()
