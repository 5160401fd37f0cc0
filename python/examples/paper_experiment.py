#!/usr/bin/env python3
"""The paper's experiment from Python: every condition on the same seeds through one vemx-server, each trial's
report downloaded, and its rooms figure (the paper's Figure 5: anomaly and plain rooms explored per condition,
summed over the trials) drawn with matplotlib.

    python3 examples/paper_experiment.py [--server HOST:PORT] [--token-file FILE] [--conditions frontier,vae,...]
                                         [--seeds 1-10] [--minutes 12] --out DIR

Writes DIR/CONDITION-SEED/ (each trial's report files), DIR/rooms.csv and DIR/rooms.png. The paper ran 10
trials of 12 minutes per condition; all of them are queued at once and the server runs them on its workers.
"""
import argparse
import csv
import pathlib
import sys

import vemx

CONDITIONS = ["frontier", "vae", "lstm-inference", "lstm-learning"]


def seeds_of(text):
    """"1-10" or "1,4,7" -> [1, ..., 10] or [1, 4, 7]."""
    seeds = []
    for part in text.split(","):
        first, dash, last = part.partition("-")
        seeds += list(range(int(first), int(last) + 1)) if dash else [int(first)]
    return seeds


def run(client, conditions, seeds, minutes, out):
    """Every trial queued at once, followed through one subscription made before the first starts; each report
    downloaded as its trial ends. Returns {condition: [report, ...]}."""
    subscription = client.subscribe("", ["events"])
    trials = {}
    for condition in conditions:
        for seed in seeds:
            started = client.start_trial(world="eight_rooms", condition=condition, seed=seed, minutes=minutes)
            trials[started.trial_id] = (condition, seed)
    print(f"{len(trials)} trials started ({', '.join(conditions)} on seeds {seeds[0]}-{seeds[-1]}, {minutes} min each)", flush=True)
    reports = {condition: [] for condition in conditions}
    waiting = set(trials)
    for event in client.events(subscription):
        if event.trial_id not in waiting or event.WhichOneof("body") != "end":
            continue
        waiting.discard(event.trial_id)
        condition, seed = trials[event.trial_id]
        report = client.download_report(event.trial_id, out / f"{condition}-{seed}").report()
        reports[condition].append(report)
        s = report["summary"]
        print(f"  {condition} seed {seed}: {s['rooms_explored']} rooms ({s['anomaly_rooms_explored']} anomalous), "
              f"{s['coverage_m2']:.0f} m2; {len(trials) - len(waiting)} of {len(trials)} done", flush=True)
        if not waiting:
            break
    client.unsubscribe(subscription)
    return reports


def rooms_table(reports):
    """Per condition: trials, anomaly rooms and plain rooms explored, summed over its trials."""
    rows = []
    for condition, runs in reports.items():
        anomaly = sum(r["summary"]["anomaly_rooms_explored"] for r in runs)
        rows.append({"condition": condition, "trials": len(runs), "anomaly_rooms": anomaly,
                     "plain_rooms": sum(r["summary"]["rooms_explored"] for r in runs) - anomaly})
    return rows


def draw(rows, path, minutes):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(1.6 * len(rows) + 3.5, 4))
    anomaly = ax.bar(x - 0.2, [r["anomaly_rooms"] for r in rows], 0.4, label="anomaly rooms", color="#d9822b")
    plain = ax.bar(x + 0.2, [r["plain_rooms"] for r in rows], 0.4, label="plain rooms", color="#8a8f98")
    ax.bar_label(anomaly, padding=2)
    ax.bar_label(plain, padding=2)
    ax.set_xticks(x, [f"{r['condition']}\n({r['trials']} trials)" for r in rows])
    ax.set_ylabel("rooms explored (sum over trials)")
    ax.set_title(f"Rooms explored per condition ({minutes:g} min trials, eight_rooms)")
    ax.set_ylim(0, max([r["anomaly_rooms"] + r["plain_rooms"] for r in rows] + [1]) * 1.2)
    ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--server", default=vemx.DEFAULT_SERVER)
    p.add_argument("--token-file")
    p.add_argument("--conditions", default=",".join(CONDITIONS))
    p.add_argument("--seeds", default="1-10")
    p.add_argument("--minutes", type=float, default=12.0)
    p.add_argument("--out", required=True, type=pathlib.Path)
    args = p.parse_args(argv)
    conditions = args.conditions.split(",")
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        p.error(f"--conditions: {', '.join(unknown)} is none of {', '.join(CONDITIONS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    with vemx.Client(args.server, token_file=args.token_file, timeout=None) as client:
        reports = run(client, conditions, seeds_of(args.seeds), args.minutes, args.out)
    rows = rooms_table(reports)
    with open(args.out / "rooms.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["condition", "trials", "anomaly_rooms", "plain_rooms"])
        writer.writeheader()
        writer.writerows(rows)
    draw(rows, args.out / "rooms.png", args.minutes)
    print(f"wrote {args.out / 'rooms.csv'} and {args.out / 'rooms.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
