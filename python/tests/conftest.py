"""A real vemx-server on loopback for the tests: $VEMX_SERVER_BIN (default build/bin/vemx-server), its data in
a temporary folder, a token, two workers. Each test gets its own authenticated connection."""
import os
import pathlib
import re
import secrets
import subprocess
import time

import pytest

import vemx

ROOT = pathlib.Path(__file__).resolve().parents[2]


def package_env():
    """The environment a subprocess needs to import the vemx the tests import (installed, or this tree's)."""
    return dict(os.environ, PYTHONPATH=str(pathlib.Path(vemx.__file__).resolve().parents[1]))


def start_server(folder, *flags):
    """vemx-server on a free loopback port with `flags`; returns (process, "127.0.0.1:PORT")."""
    binary = os.environ.get("VEMX_SERVER_BIN", str(ROOT / "build" / "bin" / "vemx-server"))
    log = open(folder / "server.log", "w+")
    process = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--data", str(folder / "data"), *flags], stdout=log, stderr=subprocess.STDOUT)
    for _ in range(300):
        match = re.search(r"listening on 127\.0\.0\.1:(\d+)", (folder / "server.log").read_text())
        if match:
            return process, f"127.0.0.1:{match.group(1)}"
        if process.poll() is not None:
            break
        time.sleep(0.05)
    process.kill()
    raise RuntimeError(f"vemx-server did not start: {(folder / 'server.log').read_text()[-800:]}")


def stop_server(process):
    process.terminate()
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("server")
    token_file = folder / "token"
    token_file.write_text(secrets.token_hex(16) + "\n")
    token_file.chmod(0o600)
    process, address = start_server(folder, "--workers", "2", "--token-file", str(token_file))
    yield {"address": address, "token_file": token_file, "folder": folder}
    stop_server(process)


@pytest.fixture
def client(server):
    with vemx.Client(server["address"], token_file=server["token_file"], timeout=120) as c:
        yield c


@pytest.fixture
def anonymous(server):
    with vemx.Client(server["address"], timeout=60) as c:
        yield c


@pytest.fixture(scope="session")
def finished_trial(server):
    """One lstm-inference trial of 0.3 minutes run to its end with the SSIM and EVENTS streams: its id and events."""
    with vemx.Client(server["address"], token_file=server["token_file"], timeout=120) as c:
        started, events = c.start_and_watch(world="eight_rooms", condition="lstm-inference", seed=3, minutes=0.3, options={"record": True})
        return started.trial_id, list(events)
