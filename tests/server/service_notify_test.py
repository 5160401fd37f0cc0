#!/usr/bin/env python3
"""vemx-server and systemd's Type=notify (sd_notify(3)), as the Debian package's unit uses it, with a socket of
its own standing for systemd: READY=1 comes once the port listens (a client connects to the port its STATUS
names), STOPPING=1 on SIGTERM before the clean exit; a socket path and an abstract "@name" both work.

Usage: service_notify_test.py VEMX_SERVER
"""
import os
import signal
import socket
import subprocess
import sys
import tempfile

failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what)
    failures += 0 if ok else 1


def run(server_bin, folder, notify_name, bind_name):
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(bind_name)
    manager.settimeout(30)
    log = open(os.path.join(folder, "server.log"), "w+")
    env = dict(os.environ, NOTIFY_SOCKET=notify_name)
    server = subprocess.Popen([server_bin, "--listen", "127.0.0.1:0", "--data", os.path.join(folder, "data"), "--workers", "1"],
                              env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        ready = manager.recv(4096).decode().split("\n")
        check(ready[0] == "READY=1", f"{notify_name}: the first message is READY=1: {ready}")
        status = next((line for line in ready if line.startswith("STATUS=listening on 127.0.0.1:")), "")
        port = int(status.rsplit(":", 1)[1]) if status else 0
        check(port > 0, f"{notify_name}: its STATUS names the port: {status!r}")
        if port:
            with socket.create_connection(("127.0.0.1", port), timeout=5):
                check(True, f"{notify_name}: a client connects to port {port} once READY=1 came")
        server.send_signal(signal.SIGTERM)
        stopping = manager.recv(4096).decode()
        check(stopping == "STOPPING=1", f"{notify_name}: SIGTERM sends STOPPING=1: {stopping!r}")
        check(server.wait(timeout=30) == 0, f"{notify_name}: then it exits 0")
    except (socket.timeout, OSError, ValueError) as e:
        check(False, f"{notify_name}: {e}; its log: {open(log.name).read()[-500:]}")
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
        manager.close()


def main():
    server_bin = sys.argv[1]
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "notify")
        run(server_bin, folder, path, path)
        abstract = f"vemx-notify-test-{os.getpid()}"
        run(server_bin, folder, "@" + abstract, "\0" + abstract)
    print(f"{failures} failure(s)")
    sys.exit(1 if failures else 0)


main()
