#!/usr/bin/env python3
"""vemx-server under one abuse at a time, as issue reports describe them, on loopback: the server's RSS and
CPU time, and a healthy client's Status round trips (p50/p99) before and during the abuse.

  bench/abuse_bench.py --server-bin build/bin/vemx-server --abuse uploads|downloads|prehello|fds

uploads   4 connections, each with 4 uploads of 256 MiB open, all but their last chunk sent, held open
downloads one connection pipelining 280 DownloadModel requests for the ConvLSTM and never reading
prehello  32 connections, each sending a 16 MiB - 1 frame before Hello, all but its last byte, held open
fds       the server at 256 open files; connections opened until the server takes no more, held open;
          then a new client must connect once they close

Prints one JSON object. Uses the Python package (python/, `import vemx`).
"""
import argparse
import hashlib
import json
import os
import re
import resource
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))
import vemx  # noqa: E402


def rss_mib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def cpu_s(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(values, p):
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


class Healthy(threading.Thread):
    """A client asking Status every 10 ms; its round trips in ms, by phase."""

    def __init__(self, pb2, port):
        super().__init__(daemon=True)
        self.client = vemx.Client(f"127.0.0.1:{port}", timeout=60)
        self.pb2 = pb2
        self.phase = "before"
        self.times = {"before": [], "during": []}
        self.errors = 0
        self.running = True

    def run(self):
        while self.running:
            request = self.pb2.Envelope()
            request.status_request.SetInParent()
            start = time.perf_counter()
            try:
                self.client.request(request)
                self.times[self.phase].append((time.perf_counter() - start) * 1000)
            except Exception:
                self.errors += 1
                return
            time.sleep(0.01)


def frame(pb2, body_setter, request_id):
    e = pb2.Envelope()
    e.request_id = request_id
    body_setter(e)
    payload = e.SerializeToString()
    return struct.pack(">I", len(payload)) + payload


def hello_socket(pb2, port):
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(frame(pb2, lambda e: e.hello.versions.append(pb2.PROTOCOL_VERSION_1), 1))
    return s


def abuse_uploads(pb2, port, manifest_json):
    held = []
    size = 256 << 20
    chunk = os.urandom(1 << 20)
    for _ in range(4):
        c = vemx.Client(f"127.0.0.1:{port}", timeout=120)
        for k in range(4):
            up = pb2.Envelope()
            up.upload_model.size = size
            up.upload_model.sha256 = hashlib.sha256(str(k).encode()).hexdigest()
            up.upload_model.manifest_json = manifest_json
            upload_id = c.request(up).upload_ready.upload_id
            for offset in range(0, size - len(chunk), len(chunk)):  # all but the last chunk
                piece = pb2.Envelope()
                piece.upload_chunk.upload_id = upload_id
                piece.upload_chunk.offset = offset
                piece.upload_chunk.data = chunk
                c.send(piece)
        held.append(c)
    return held


def abuse_downloads(pb2, port):
    s = hello_socket(pb2, port)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    for i in range(280):
        s.sendall(frame(pb2, lambda e: setattr(e.download_model, "model", "baseline-convlstm"), 2 + i))
    return [s]


def abuse_prehello(pb2, port):
    held = []
    for _ in range(32):
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(struct.pack(">I", (16 << 20) - 1))
        try:
            s.sendall(b"\0" * ((16 << 20) - 2))
        except OSError:
            pass  # refused at its prefix and closed
        held.append(s)
    return held


def abuse_fds(pb2, port):
    held = []
    for _ in range(400):
        try:
            held.append(hello_socket(pb2, port))
        except OSError:
            break
    return held


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--server-bin", required=True)
    ap.add_argument("--abuse", required=True, choices=["uploads", "downloads", "prehello", "fds"])
    ap.add_argument("--hold-s", type=float, default=20.0, help="how long the abuse is held (default 20)")
    args = ap.parse_args()
    pb2 = vemx.wire
    work = tempfile.mkdtemp(prefix="vemx-abuse-")
    log = open(os.path.join(work, "server.log"), "w")

    def limit_files():
        resource.setrlimit(resource.RLIMIT_NOFILE, (256, 256))

    server = subprocess.Popen([args.server_bin, "--listen", "127.0.0.1:0", "--data", os.path.join(work, "data"), "--workers", "1"],
                              stdout=log, stderr=subprocess.STDOUT, preexec_fn=limit_files if args.abuse == "fds" else None)
    port = None
    for _ in range(400):
        text = open(log.name).read()
        if "listening on 127.0.0.1:" in text:
            port = int(re.search(r"listening on 127\.0\.0\.1:(\d+)", text).group(1))
            break
        time.sleep(0.05)
    if port is None:
        sys.exit("abuse_bench: the server did not start:\n" + open(log.name).read())
    manifest = open(os.path.join(HERE, "..", "model_store", "defaults", "baseline-convlstm.pt.json")).read()
    manifest_json = json.dumps({k: v for k, v in json.loads(manifest).items() if k != "id"})

    healthy = Healthy(pb2, port)
    healthy.start()
    time.sleep(3)
    rss_start, cpu_start = rss_mib(server.pid), cpu_s(server.pid)
    healthy.phase = "during"
    rss_peak = rss_start
    sampling = True

    def sample():
        nonlocal rss_peak
        while sampling:
            rss_peak = max(rss_peak, rss_mib(server.pid))
            time.sleep(0.2)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    begun = time.monotonic()
    held = {"uploads": lambda: abuse_uploads(pb2, port, manifest_json), "downloads": lambda: abuse_downloads(pb2, port),
            "prehello": lambda: abuse_prehello(pb2, port), "fds": lambda: abuse_fds(pb2, port)}[args.abuse]()
    set_up_s = time.monotonic() - begun
    time.sleep(args.hold_s)
    rss_held, cpu_held = rss_mib(server.pid), cpu_s(server.pid)
    for h in held:
        (h.socket if isinstance(h, vemx.Client) else h).close()
    time.sleep(2)
    healthy.running = False
    sampling = False
    after = {}
    try:
        c = vemx.Client(f"127.0.0.1:{port}", timeout=10)
        request = pb2.Envelope()
        request.status_request.SetInParent()
        after["status_connections"] = c.request(request).status.connections
        after["new_client_connects"] = True
    except Exception as e:
        after["new_client_connects"] = str(e)
    rss_after = rss_mib(server.pid)
    server.terminate()
    server.wait(timeout=60)
    text = open(log.name).read()
    out = {
        "abuse": args.abuse,
        "connections_held": len(held),
        "set_up_s": round(set_up_s, 2),
        "held_s": args.hold_s,
        "server_rss_mib": {"start": round(rss_start), "peak": round(rss_peak), "held": round(rss_held), "after_close": round(rss_after)},
        "server_cpu_s_while_held": round(cpu_held - cpu_start, 2),
        "healthy_status_ms": {
            phase: {"n": len(t), "p50": percentile(t, 50), "p99": percentile(t, 99), "max": max(t) if t else None}
            for phase, t in healthy.times.items()
        },
        "healthy_errors": healthy.errors,
        "log_lines": text.count("\n"),
        "log_accept_warnings": text.count("accept"),
        **after,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
