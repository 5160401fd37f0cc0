#!/usr/bin/python3
"""The experiment's figures (the paper's Figures 5-9) from the CSV files `vemx experiment` writes.

    plot_experiment.py DIR

reads DIR/rooms.csv, ssim_by_kind.csv, ssim_trace.csv, ssim_map.csv with ssim_map.json and
ssim_map_grid.png, forgetting.csv and memory_versions.csv (each only if it is there), and writes each figure as DIR/NAME.png (for
the terminal) and DIR/NAME.pdf (for papers). Prints the files it wrote, one per line.

It runs on the system's interpreter, /usr/bin/python3, which has Debian's python3-matplotlib (`vemx experiment`
runs it so too): a pyenv or conda `python3` first on PATH may have no matplotlib.
"""
import argparse
import csv
import functools
import json
import os

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

ANOMALOUS = "#1f77b4"
PLAIN = "#ff7f0e"


def rows(path):
    """The CSV's rows as dicts; none when the experiment had no data for it (e.g. no SSIM for frontier)."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def save(fig, out, name, written):
    fig.tight_layout()
    for ext in ("png", "pdf"):
        path = os.path.join(out, f"{name}.{ext}")
        fig.savefig(path, dpi=150)
        written.append(path)
    plt.close(fig)


def csv_figure(name):
    """A figure drawn from DIR/NAME.csv's rows, saved as DIR/NAME.png and .pdf; none when the CSV has no rows.
    The decorated function takes the rows and returns the figure."""

    def wrap(draw):
        @functools.wraps(draw)
        def figure(out, written):
            data = rows(os.path.join(out, f"{name}.csv"))
            if data:
                save(draw(data), out, name, written)

        return figure

    return wrap


@csv_figure("rooms")
def rooms_figure(data):
    """Figure 5: anomaly and plain rooms explored per condition, summed over the trials."""
    names = [r["condition"] for r in data]
    anomaly = [int(r["anomaly_rooms"]) for r in data]
    plain = [int(r["plain_rooms"]) for r in data]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 3.5, 4))
    bars_a = ax.bar(x - 0.2, anomaly, 0.4, label="anomaly rooms", color=ANOMALOUS)
    bars_p = ax.bar(x + 0.2, plain, 0.4, label="plain rooms", color=PLAIN)
    ax.bar_label(bars_a, padding=2)
    ax.bar_label(bars_p, padding=2)
    ax.set_xticks(x, [f"{n}\n({r['trials']} trials)" for n, r in zip(names, data)])
    ax.set_ylabel("rooms explored (sum over trials)")
    ax.set_title("Rooms explored per condition")
    ax.set_ylim(0, max(anomaly + plain + [1]) * 1.2)
    ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return fig


@csv_figure("ssim_by_kind")
def ssim_by_kind_figure(data):
    """Figure 8: SSIM per room kind, mean and standard deviation over the clips scored inside."""
    kinds = [r["kind"] for r in data]
    mean = [float(r["mean"]) for r in data]
    std = [float(r["std"]) for r in data]
    colours = [PLAIN if k == "none" else ANOMALOUS for k in kinds]
    fig, ax = plt.subplots(figsize=(1.3 * len(kinds) + 2.5, 4))
    x = np.arange(len(kinds))
    ax.bar(x, mean, 0.6, yerr=std, capsize=4, color=colours)
    for xi, m, s, r in zip(x, mean, std, data):
        ax.annotate(f"{m:.3f}\nn={r['samples']}", (xi, min(m + s, 1.0)), textcoords="offset points", xytext=(0, 4), ha="center", fontsize=8)
    ax.set_xticks(x, [k.replace("_", " ") for k in kinds])
    ax.set_ylim(max(0.0, min(m - s for m, s in zip(mean, std)) - 0.1), 1.08)
    ax.set_ylabel("SSIM (clip vs. reconstruction)")
    ax.set_xlabel("room kind (orange: plain)")
    ax.set_title(f"SSIM per room kind, {data[0]['condition']} (mean ± s.d.)")
    return fig


@csv_figure("ssim_trace")
def ssim_trace_figure(data):
    """Figure 7: one trial's SSIM over time, the rooms it was in as bands."""
    t = np.array([float(r["t_s"]) for r in data])
    ssim = np.array([float(r["ssim"]) if r["ssim"] else np.nan for r in data])
    fig, ax = plt.subplots(figsize=(9, 3.6))
    start = None
    for i, r in enumerate(data + [{"room": ""}]):
        room = r["room"]
        if start is not None and (i == len(data) or room != data[start]["room"]):
            anomalous = data[start]["anomalous"] == "true"
            end = t[i] if i < len(data) else t[-1]
            ax.axvspan(t[start], end, color=ANOMALOUS if anomalous else PLAIN, alpha=0.18, lw=0)
            ax.text(t[start], 1.005, data[start]["kind"].replace("_", " "), fontsize=7, rotation=30, va="bottom")
            start = None
        if start is None and i < len(data) and room:
            start = i
    ax.plot(t, ssim, color="#333333", lw=1.2, label="SSIM")
    ax.set_xlim(0, t[-1] if len(t) else 1)
    finite = ssim[np.isfinite(ssim)]
    ax.set_ylim(max(0.0, (finite.min() if len(finite) else 0.5) - 0.05), 1.0)
    ax.set_xlabel("robot time (s)")
    ax.set_ylabel("SSIM")
    ax.set_title(f"SSIM over time, {data[0]['condition']} seed {data[0]['seed']} (bands: blue anomalous rooms, orange plain)", pad=34)
    return fig


def ssim_map_figure(out, written):
    """Figure 6: one trial's map with its path coloured by SSIM."""
    meta_path = os.path.join(out, "ssim_map.json")
    if not os.path.exists(meta_path):
        return
    meta = json.load(open(meta_path))
    grid = plt.imread(os.path.join(out, "ssim_map_grid.png"))
    data = rows(os.path.join(out, "ssim_map.csv"))
    x0, y0 = meta["origin_x"], meta["origin_y"]
    extent = [x0, x0 + meta["width"] * meta["resolution_m"], y0, y0 + meta["height"] * meta["resolution_m"]]
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.imshow(grid, cmap="gray", vmin=0, vmax=1, extent=extent, origin="upper", interpolation="nearest")
    pts = [r for r in data if r["ssim"]]
    if pts:
        xs = np.array([float(r["x"]) for r in pts])
        ys = np.array([float(r["y"]) for r in pts])
        ss = np.array([float(r["ssim"]) for r in pts])
        dx, dy = np.cos([float(r["yaw"]) for r in pts]), np.sin([float(r["yaw"]) for r in pts])
        q = ax.quiver(xs, ys, dx, dy, ss, cmap="RdYlBu", angles="xy", scale=40, width=0.004)
        bar = fig.colorbar(q, ax=ax, shrink=0.8)
        bar.set_label("SSIM")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.set_title(f"Path coloured by SSIM, {meta['condition']} seed {meta['seed']}")
    save(fig, out, "ssim_map", written)


@csv_figure("forgetting")
def forgetting_figure(data):
    """Figure 9: the learner's held-out SSIM over a trial, marked after anomalous and plain rooms."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    seeds = sorted({r["seed"] for r in data}, key=int)
    for seed in seeds:
        trial = [r for r in data if r["seed"] == seed]
        ax.plot([float(r["t_s"]) for r in trial], [float(r["held_out_ssim"]) for r in trial], color="#999999", lw=0.8)
    for anomalous, colour, label in (("true", ANOMALOUS, "after an anomalous room"), ("false", PLAIN, "after a plain room")):
        pts = [r for r in data if r["after_room"] and r["anomalous"] == anomalous]
        ax.scatter([float(r["t_s"]) for r in pts], [float(r["held_out_ssim"]) for r in pts], color=colour, s=18, label=label, zorder=3)
    start = [r for r in data if not r["after_room"]]
    ax.scatter([float(r["t_s"]) for r in start], [float(r["held_out_ssim"]) for r in start], color="black", marker="x", s=20, label="start")
    ax.set_xlim(0, max([float(r["t_s"]) for r in data] + [60.0]) * 1.02)
    ax.set_xlabel("robot time (s)")
    ax.set_ylabel("held-out SSIM (empty world)")
    ax.set_title(f"Forgetting: the learner on held-out baseline clips ({len(seeds)} trials)")
    ax.legend(loc="lower left", fontsize=8, frameon=False)
    return fig


@csv_figure("memory_versions")
def memory_versions_figure(data):
    """Figure 9 across trials: a shared memory's held-out SSIM at each version, the trials that learnt it
    shaded with the rooms each explored."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    measured = [r for r in data if r["held_out_ssim"]]
    ax.plot([int(r["version"]) for r in measured], [float(r["held_out_ssim"]) for r in measured], color="#444444", lw=1.0, marker="o",
            ms=4, zorder=3)
    resets = [r for r in measured if r["reason"] == "reset"]
    ax.scatter([int(r["version"]) for r in resets], [float(r["held_out_ssim"]) for r in resets], color="black", marker="x", s=40,
               label="reset", zorder=4)
    # One shaded span per learning trial, labelled with its seed and the rooms it explored.
    trials = []
    for r in data:
        if r["reason"] == "learnt" and (not trials or trials[-1][0] != r["trial_id"]):
            trials.append([r["trial_id"], r, int(r["version"]), int(r["version"])])
        elif r["reason"] == "learnt":
            trials[-1][3] = int(r["version"])
    for i, (trial_id, first, lo, hi) in enumerate(trials):
        ax.axvspan(lo - 0.5, hi + 0.5, color="#888888", alpha=0.16 if i % 2 == 0 else 0.06, lw=0)
        label = f"seed {first['seed']}" if first["seed"] else trial_id
        if first["anomaly_rooms"]:
            label += f"\n{first['anomaly_rooms']} anom. / {first['plain_rooms']} plain"
        ax.text((lo + hi) / 2, 1.01, label, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7)
    ax.set_xlim(0.5, max(int(r["version"]) for r in data) + 0.5)
    ax.set_xlabel("memory version")
    ax.set_ylabel("held-out SSIM (empty world)")
    ax.set_title(f"The shared memory over {len(trials)} learning trials: held-out SSIM per version", pad=28)
    if resets:
        ax.legend(loc="lower left", fontsize=8, frameon=False)
    return fig


def main():
    parser = argparse.ArgumentParser(
        description="Draws the figures of a `vemx experiment` folder (the paper's Figures 5-9) from its CSVs, as PNG and PDF; "
        "prints the files it wrote, one per line.")
    parser.add_argument("dir", metavar="DIR", help="the experiment's folder (--out of vemx experiment), with its rooms.csv")
    out = parser.parse_args().dir
    if not os.path.isdir(out):
        parser.error(f"DIR: no folder '{out}'")
    if not os.path.exists(os.path.join(out, "rooms.csv")):
        parser.error(f"DIR: '{out}' has no rooms.csv (is it a vemx experiment's folder? vemx experiment --collect {out} writes its CSVs)")
    written = []
    for figure in (rooms_figure, ssim_by_kind_figure, ssim_trace_figure, ssim_map_figure, forgetting_figure, memory_versions_figure):
        figure(out, written)
    for path in written:
        print(path)


if __name__ == "__main__":
    main()
