"""examples/paper_experiment.py, run as a researcher runs it, on two conditions and two seeds of short trials:
its rooms.csv sums what the reports it downloaded say, and it draws rooms.png."""
import csv
import json
import subprocess
import sys

from conftest import ROOT, package_env


def test_the_paper_experiment_example_downloads_every_report_and_draws_the_rooms_figure(server, tmp_path):
    out = tmp_path / "experiment"
    run = subprocess.run([sys.executable, str(ROOT / "python" / "examples" / "paper_experiment.py"), "--server", server["address"],
                          "--token-file", str(server["token_file"]), "--conditions", "frontier,lstm-inference", "--seeds", "1-2",
                          "--minutes", "0.3", "--out", str(out)], capture_output=True, text=True, timeout=600, env=package_env())
    assert run.returncode == 0, run.stderr
    assert "4 trials started" in run.stdout and f"wrote {out / 'rooms.csv'}" in run.stdout
    rows = list(csv.DictReader(open(out / "rooms.csv")))
    assert [r["condition"] for r in rows] == ["frontier", "lstm-inference"]
    for row in rows:
        reports = [json.load(open(out / f"{row['condition']}-{seed}" / "report.json"))["summary"] for seed in (1, 2)]
        assert all(r["condition"] == row["condition"] and r["sim_time_s"] == 18.0 for r in reports)
        anomaly = sum(r["anomaly_rooms_explored"] for r in reports)
        assert (int(row["trials"]), int(row["anomaly_rooms"]), int(row["plain_rooms"])) == (
            2, anomaly, sum(r["rooms_explored"] for r in reports) - anomaly)
    assert (out / "rooms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
