"""The Python package against a real vemx-server, each test from a sentence of proto/PROTOCOL.md (its section in
the test's docstring): every request, each error code a client can cause, a stream to its End, a report and a
recording downloaded and their bytes checked."""
import hashlib
import json
import socket
import struct
import subprocess
import sys

import pytest

import vemx
from vemx import wire

from conftest import ROOT, package_env, start_server, stop_server

MODELS = ROOT / "model_store" / "defaults"


def frame(envelope):
    payload = envelope.SerializeToString()
    return struct.pack(">I", len(payload)) + payload


def read_frame(sock):
    def exact(n):
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("closed")
            data += chunk
        return data
    (length,) = struct.unpack(">I", exact(4))
    envelope = wire.Envelope()
    envelope.ParseFromString(exact(length))
    return envelope


def raw(server):
    host, port = vemx.parse_server(server["address"])
    return socket.create_connection((host, port), timeout=30)


def said_hello(server):
    """A raw connection past its Hello (request id 1) and Welcome."""
    sock = raw(server)
    hello = wire.Envelope(request_id=1)
    hello.hello.versions.append(wire.PROTOCOL_VERSION_1)
    sock.sendall(frame(hello))
    assert read_frame(sock).HasField("welcome")
    return sock


# ---- §3 Handshake, §4 Authentication -------------------------------------------------------------------

def test_welcome_says_version_1_capabilities_and_whether_the_token_was_right(client, anonymous):
    """§3: Welcome's version is PROTOCOL_VERSION_1, server_version "0.1.0", the capabilities in their order;
    authenticated is true with the right token, false without one on a server that has a token."""
    w = client.welcome
    assert w.version == wire.PROTOCOL_VERSION_1 and w.server_version == "0.1.0"
    assert list(w.capabilities) == ["trials", "streams", "reports", "models", "memories", "sim", "condition:frontier", "condition:vae",
                                    "condition:lstm-inference", "condition:lstm-learning", "hot-swap"]
    assert w.authenticated and not anonymous.welcome.authenticated
    assert w.max_frame_bytes == 16777216 and w.chunk_bytes == 1048576


def test_a_mutating_request_without_the_token_is_unauthenticated_and_reads_are_open(anonymous):
    """§4: StartTrial without the token: UNAUTHENTICATED naming the request and the way out; reads are allowed."""
    with pytest.raises(vemx.Unauthenticated) as refused:
        anonymous.start_trial(minutes=0.1)
    assert refused.value.code == wire.UNAUTHENTICATED
    assert refused.value.message == ("start_trial: needs the server's token, and no token was given: give the server's token file "
                                     "with --token-file FILE")
    assert anonymous.status().workers == 2  # the connection stays open


def test_a_wrong_token_is_told_so(server):
    with vemx.Client(server["address"], token="guess") as c:
        assert not c.welcome.authenticated
        with pytest.raises(vemx.Unauthenticated, match="the token given is wrong"):
            c.create_memory("nope", "baseline-convlstm")


def test_hello_without_version_1_is_a_version_mismatch(server):
    """§3: versions lacking 1: VERSION_MISMATCH, then the connection is closed."""
    with raw(server) as sock:
        hello = wire.Envelope(request_id=1)
        hello.hello.client = "test"
        sock.sendall(frame(hello))
        answer = read_frame(sock)
        assert answer.request_id == 1 and answer.error.code == wire.VERSION_MISMATCH
        assert sock.recv(1) == b""


def test_a_request_before_hello_and_a_second_hello_are_hello_required(server):
    """§3: any other request before Hello: HELLO_REQUIRED, the connection stays open; a second Hello likewise."""
    with raw(server) as sock:
        status = wire.Envelope(request_id=7)
        status.status_request.SetInParent()
        sock.sendall(frame(status))
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (7, wire.HELLO_REQUIRED)
        hello = wire.Envelope(request_id=8)
        hello.hello.versions.append(wire.PROTOCOL_VERSION_1)
        sock.sendall(frame(hello))
        assert read_frame(sock).HasField("welcome")
        hello.request_id = 9
        sock.sendall(frame(hello))
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (9, wire.HELLO_REQUIRED)


def test_bad_frames_not_an_envelope_unknown_message_and_too_large(server):
    """§9: bytes that do not parse: NOT_AN_ENVELOPE (id 0, stays open); no body or a server's body:
    UNKNOWN_MESSAGE; a length prefix above max_frame_bytes: FRAME_TOO_LARGE, closed."""
    with said_hello(server) as sock:
        sock.sendall(struct.pack(">I", 3) + b"\xff\xff\xff")
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (0, wire.NOT_AN_ENVELOPE)
        welcome = wire.Envelope(request_id=2)
        welcome.welcome.server_version = "me"
        sock.sendall(frame(welcome))
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (2, wire.UNKNOWN_MESSAGE)
        sock.sendall(struct.pack(">I", 16777217))
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (0, wire.FRAME_TOO_LARGE)
        assert sock.recv(1) == b""


def test_a_stream_that_ends_inside_a_frame_is_a_truncated_frame(server):
    """§9: the client's stream ended inside a frame: TRUNCATED_FRAME (id 0), then closed."""
    with said_hello(server) as sock:
        sock.sendall(struct.pack(">I", 100) + b"\x08\x01")
        sock.shutdown(socket.SHUT_WR)
        answer = read_frame(sock)
        assert (answer.request_id, answer.error.code) == (0, wire.TRUNCATED_FRAME)
        assert sock.recv(1) == b""


def test_every_error_code_has_its_class():
    """§9: one exception class per code, carrying it."""
    for name, number in wire.ErrorCode.items():
        if number == 0:
            continue
        cls = vemx.errors.ERROR_CLASSES[number]
        assert issubclass(cls, vemx.VemxError) and cls.code == number
        error = vemx.errors.error_from(wire.Error(code=number, message="why"))
        assert type(error) is cls and error.code_name == name and str(error) == f"{name}: why"
    assert type(vemx.errors.error_from(wire.Error(code=99, message="new"))) is vemx.VemxError


# ---- §5.1 Status, §5.2-5.3 Trials ---------------------------------------------------------------------

def test_status_lists_worlds_conditions_and_the_shipped_models(client):
    """§5.1: worlds, conditions, models; connections counts the asking one."""
    s = client.status()
    assert list(s.worlds)[:4] == ["eight_rooms", "eight_rooms_empty", "eight_rooms_still", "noisy_tv"]
    assert list(s.conditions) == ["frontier", "vae", "lstm-inference", "lstm-learning"]
    tags = {tag for m in s.models for tag in m.tags}
    assert {"baseline-convlstm", "baseline-vae"} <= tags
    assert s.workers == 2 and s.queue_capacity == 64 and s.connections >= 1


def test_start_trial_refusals_name_the_field(client):
    """§5.2: an unknown condition or a minutes out of range is INVALID_ARGUMENT naming it; an unknown world or
    model NOT_FOUND; a model of the wrong architecture INCOMPATIBLE_MODEL."""
    with pytest.raises(vemx.InvalidArgument, match=r"^INVALID_ARGUMENT: condition: unknown condition 'curious'"):
        client.start_trial(condition="curious")
    with pytest.raises(vemx.InvalidArgument, match=r"^INVALID_ARGUMENT: minutes: "):
        client.start_trial(minutes=-1)
    with pytest.raises(vemx.NotFound, match=r"world"):
        client.start_trial(world="atlantis")
    with pytest.raises(vemx.NotFound, match=r"model"):
        client.start_trial(condition="lstm-inference", model="no-such-model")
    with pytest.raises(vemx.IncompatibleModel, match=r"^INCOMPATIBLE_MODEL: model: the lstm-inference condition needs a convlstm model, not a vae"):
        client.start_trial(condition="lstm-inference", model="baseline-vae")
    with pytest.raises(vemx.InvalidArgument, match=r"^INVALID_ARGUMENT: options\.curiosity\.colour: "):
        client.start_trial(options={"curiosity.colour": "red"})


def test_a_trial_streams_ssim_and_events_to_its_end(finished_trial):
    """§6.2-6.3: SSIM once per scored clip with 10 frame_ssim values in [-1, 1] for a ConvLSTM condition; one
    TrialEnd, last, with reason time_limit and state finished at the trial's final robot time."""
    trial_id, events = finished_trial
    assert all(e.trial_id == trial_id for e in events)
    ssim = [e.ssim for e in events if e.WhichOneof("body") == "ssim"]
    assert len(ssim) > 50 and all(len(s.frame_ssim) == 10 and -1 <= s.ssim <= 1 for s in ssim)
    assert all(abs(s.ssim - sum(s.frame_ssim) / 10) < 1e-9 for s in ssim)
    ends = [e for e in events if e.WhichOneof("body") == "end"]
    assert len(ends) == 1 and events[-1] is ends[0]
    assert (ends[0].end.reason, ends[0].end.state) == ("time_limit", "finished") and abs(ends[0].t_s - 18.0) < 0.15
    assert any(e.WhichOneof("body") == "coverage" for e in events)


def test_list_trials_and_stopping_an_ended_trial(client, finished_trial):
    """§5.3: ListTrials newest first with the trial's values; StopTrial of an ended trial FAILED_PRECONDITION, of
    an unknown one NOT_FOUND."""
    trial_id, _ = finished_trial
    info = next(t for t in client.list_trials() if t.trial_id == trial_id)
    assert (info.state, info.condition, info.seed, info.minutes, info.world) == ("finished", "lstm-inference", 3, 0.3, "eight_rooms")
    assert info.recorded and info.recording_bytes > 0 and len(info.model) == 64
    with pytest.raises(vemx.FailedPrecondition, match="has already ended"):
        client.stop_trial(trial_id)
    with pytest.raises(vemx.NotFound):
        client.stop_trial("t999999")
    with pytest.raises(vemx.InvalidArgument, match="list_trials.limit"):
        client.list_trials(100001)


def test_a_running_trial_stopped_ends_stopped_with_its_report(client, tmp_path):
    """§5.3: StopTrial of a running trial: state running, then it ends as stopped, with its report."""
    started, events = client.start_and_watch(ssim=False, world="eight_rooms", condition="frontier", seed=2, minutes=5)
    assert started.queue_position == 0
    assert client.stop_trial(started.trial_id) == "running"
    end = list(events)[-1]
    assert (end.end.reason, end.end.state) == ("stopped", "stopped")
    files = client.download_report(started.trial_id, tmp_path)
    assert files.report()["summary"]["end_reason"] == "stopped"


def test_a_running_trials_model_swapped_takes_effect_at_its_next_tick(client):
    """§5.4: SwapModel with a trial_id replaces the running trial's model at its next tick: ModelSwapped, then a
    ModelSwap event with the full id on EVENTS, before its end."""
    convlstm = next(m for m in client.list_models() if "baseline-convlstm" in m.tags)
    started, events = client.start_and_watch(ssim=False, world="eight_rooms", condition="lstm-inference", seed=6, minutes=3)
    seen, asked = [], False
    for event in events:
        seen.append(event)
        body = event.WhichOneof("body")
        if body == "coverage" and not asked:  # it runs: swap its model
            swapped = client.swap_model(convlstm.id, trial_id=started.trial_id)
            assert (swapped.model_id, swapped.trial_id) == (convlstm.id, started.trial_id)
            asked = True
        elif body == "model_swap":  # it took effect: enough
            client.stop_trial(started.trial_id)
    swaps = [e.model_swap.model_id for e in seen if e.WhichOneof("body") == "model_swap"]
    assert swaps == [convlstm.id] and seen[-1].end.reason == "stopped"


def test_watch_of_an_ended_trial_yields_nothing_and_of_an_unknown_one_is_not_found(client, finished_trial):
    """§6.1: subscribing to a trial that has ended succeeds and delivers nothing; to no trial: NOT_FOUND."""
    assert list(client.watch(finished_trial[0])) == []
    with pytest.raises(vemx.NotFound):
        list(client.watch("t999999"))
    with pytest.raises(vemx.InvalidArgument):
        client.subscribe("", ["ssim"], map_period_s=0.1)
    with pytest.raises(vemx.NotFound):
        client.unsubscribe(12345)


def test_maps_stream_run_length_encoded_grids(client):
    """§6.5: MAP snapshots whose runs add up to width x height cells of -1, 0 or 100."""
    started, events = client.start_and_watch(ssim=False, events=False, maps=True, map_period_s=0.2, world="eight_rooms", condition="frontier",
                                             seed=5, minutes=0.2)
    maps = [e.map for e in events if e.WhichOneof("body") == "map"]
    assert maps
    m = maps[-1]
    data, i, cells, values = m.cells_rle, 0, 0, set()
    while i < len(data):
        run, shift = 0, 0
        while True:
            byte = data[i]
            i += 1
            run |= (byte & 0x7F) << shift
            shift += 7
            if byte < 0x80:
                break
        values.add(struct.unpack("b", data[i:i + 1])[0])
        i += 1
        cells += run
    assert cells == m.width * m.height and values <= {-1, 0, 100} and 0 in values and m.resolution_m == 0.05


# ---- §7 Reports ---------------------------------------------------------------------------------------

def test_the_report_and_recording_download_with_their_sha256(client, finished_trial, tmp_path):
    """§7: report.json, map.png, map.pgm, map.yaml, then recording.mcap, each of the header's size and SHA-256;
    the report JSON is schema 5 and agrees with the header; the recording is a whole MCAP file."""
    trial_id, _ = finished_trial
    files = client.download_report(trial_id, tmp_path, recording=True)
    assert list(files.paths) == ["report.json", "map.png", "map.pgm", "map.yaml", "recording.mcap"]
    for f in files.header.files:
        data = files.paths[f.name].read_bytes()
        assert len(data) == f.size and hashlib.sha256(data).hexdigest() == f.sha256
    report = files.report()
    assert report["schema_version"] == 6 and report["summary"]["sim_time_s"] == files.header.sim_time_s
    assert files.paths["map.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert files.paths["map.pgm"].read_bytes()[:2] == b"P5"
    mcap = files.paths["recording.mcap"].read_bytes()
    assert mcap[:8] == b"\x89MCAP0\r\n" and mcap[-8:] == b"\x89MCAP0\r\n"
    assert json.loads(client.get_report(trial_id).report_json)["summary"] == report["summary"]


def test_a_report_that_does_not_exist(client):
    """§7: NOT_FOUND for no trial."""
    with pytest.raises(vemx.NotFound):
        client.get_report("t999999")


# ---- §5.4, §8 Models -----------------------------------------------------------------------------------

def test_download_upload_tag_and_swap_a_model(client, tmp_path):
    """§7 DownloadModel: the weights, whose SHA-256 is the id; §8: storing the same weights again keeps the first
    manifest and tags it; TagModel; SwapModel of a role."""
    convlstm = next(m for m in client.list_models() if "baseline-convlstm" in m.tags)
    got = client.download_model("baseline-convlstm", tmp_path / "w.pt")
    assert got.id == convlstm.id and hashlib.sha256((tmp_path / "w.pt").read_bytes()).hexdigest() == convlstm.id
    progress = []
    stored = client.upload_model(tmp_path / "w.pt", json.loads(convlstm.manifest_json), tag="again", progress=lambda s, t: progress.append((s, t)))
    assert stored.id == convlstm.id and "again" in stored.tags
    assert progress[-1] == ((tmp_path / "w.pt").stat().st_size,) * 2
    assert "copy" in client.tag_model(convlstm.id, "copy").tags
    swapped = client.swap_model("copy", role="baseline-convlstm")
    assert swapped.model_id == convlstm.id and swapped.role == "baseline-convlstm"
    with pytest.raises(vemx.IncompatibleModel):
        client.swap_model("baseline-vae", role="baseline-convlstm")
    with pytest.raises(vemx.NotFound):
        client.download_model("no-such-model", tmp_path / "x.pt")
    with pytest.raises(vemx.InvalidArgument, match="tag"):
        client.tag_model(convlstm.id, "Bad Tag")


def test_an_upload_whose_bytes_do_not_hash_to_its_sha256(client, tmp_path):
    """§8: weights that do not load into the manifest's model: INCOMPATIBLE_MODEL; the last chunk of bytes that do
    not hash to the declared sha256: CHECKSUM_MISMATCH, under that chunk's request id."""
    manifest = json.loads((MODELS / "baseline-convlstm.pt.json").read_text())
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch archive")
    with pytest.raises(vemx.IncompatibleModel):
        client.upload_model(bad, manifest)
    # The package always declares the true SHA-256, so this upload is sent message by message.
    data = (MODELS / "baseline-convlstm.pt").read_bytes()
    upload = wire.Envelope()
    upload.upload_model.size, upload.upload_model.sha256, upload.upload_model.manifest_json = len(data), "0" * 64, json.dumps(manifest)
    ready = client.request(upload).upload_ready
    chunk = wire.Envelope()
    chunk.upload_chunk.upload_id, chunk.upload_chunk.offset, chunk.upload_chunk.data, chunk.upload_chunk.last = ready.upload_id, 0, data, True
    chunk_id = client.send(chunk)
    with pytest.raises(vemx.ChecksumMismatch, match="sha256"):
        client.answer(chunk_id)
    assert client.status().workers == 2  # the connection stays open


# ---- §5.7 Memories -------------------------------------------------------------------------------------

def test_memories_create_list_history_snapshot_reset_delete(client):
    """§5.7: a memory from a model (version 1, reason created), its history, a snapshot tag, a reset to version 1
    (version 2, reason reset), and its deletion; a taken name ALREADY_EXISTS, a bad one INVALID_ARGUMENT."""
    created = client.create_memory("py-mem", "baseline-convlstm")
    assert (created.name, created.architecture, created.current.version, created.current.reason) == ("py-mem", "convlstm", 1, "created")
    assert "py-mem" in [m.name for m in client.list_memories()]
    with pytest.raises(vemx.AlreadyExists):
        client.create_memory("py-mem", "baseline-convlstm")
    with pytest.raises(vemx.InvalidArgument, match="name"):
        client.create_memory("Py Mem", "baseline-convlstm")
    snapshot = client.snapshot_memory("py-mem", "py-mem-v1")
    assert snapshot.version == 1 and snapshot.model_id == created.current.model_id
    reset = client.reset_memory("py-mem", "1")
    assert (reset.version, reset.reason, reset.model_id) == (2, "reset", created.current.model_id)
    assert [v.version for v in client.memory_history("py-mem")] == [1, 2]
    subscription = client.subscribe(streams=["memory"], memory="py-mem")  # §5.7: the MEMORY stream of its versions
    client.reset_memory("py-mem", "v2")
    event = next(client.events(subscription))
    assert (event.memory_version.memory, event.memory_version.version, event.memory_version.reason) == ("py-mem", 3, "reset")
    client.unsubscribe(subscription)
    assert client.delete_memory("py-mem") == "py-mem"
    with pytest.raises(vemx.NotFound):
        client.memory_history("py-mem")


# ---- §9 the errors of a server's state ---------------------------------------------------------------

def test_queue_full_idle_timeout_and_shutting_down(tmp_path):
    """§9: StartTrial with the queue at its bound: QUEUE_FULL; a silent connection: IDLE_TIMEOUT (id 0, closed);
    the server stopping: SHUTTING_DOWN, the last frame."""
    config = tmp_path / "server.yaml"
    config.write_text("workers: 1\nqueue_capacity: 1\nidle_timeout_s: 1\n")
    process, address = start_server(tmp_path, "--config", str(config))
    try:
        with vemx.Client(address) as c:
            c.start_trial(minutes=5)  # runs
            assert c.start_trial(minutes=5).queue_position == 1  # waits
            with pytest.raises(vemx.QueueFull):
                c.start_trial(minutes=5)
        with vemx.Client(address) as idle:
            with pytest.raises(vemx.IdleTimeout):
                next(idle.events())
        with vemx.Client(address) as c:
            process.terminate()
            with pytest.raises(vemx.ShuttingDown):
                next(c.events())
    finally:
        stop_server(process)


def test_tls_required_on_a_port_that_speaks_tls(tmp_path):
    """§1, §9: a plain connection to a TLS port gets TLS_REQUIRED in clear; with the CA it speaks TLS."""
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert), "-days", "1",
                    "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"], check=True, capture_output=True)
    key.chmod(0o600)
    process, address = start_server(tmp_path, "--tls-cert", str(cert), "--tls-key", str(key))
    try:
        with pytest.raises(vemx.TlsRequired):
            vemx.Client(address)
        with vemx.Client(address, ca_file=cert) as c:
            assert c.status().server_version == "0.1.0"
    finally:
        stop_server(process)


# ---- python -m vemx ------------------------------------------------------------------------------------

def test_the_command_line_runs_a_trial_and_says_refusals_with_exit_codes(server, tmp_path):
    """python3 -m vemx: run writes the report files; a refusal exits 1 naming the code; no server exits 3."""
    cli = [sys.executable, "-m", "vemx", "--server", server["address"], "--token-file", str(server["token_file"])]
    run = subprocess.run(cli + ["run", "--seed", "4", "--minutes", "0.2", "--out", str(tmp_path / "run")], capture_output=True, text=True, env=package_env())
    assert run.returncode == 0, run.stderr
    assert "trial ended: time_limit (finished)" in run.stdout and "report: " in run.stdout
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["map.pgm", "map.png", "map.yaml", "report.json"]
    refused = subprocess.run(cli + ["run", "--world", "atlantis", "--out", str(tmp_path / "x")], capture_output=True, text=True, env=package_env())
    assert refused.returncode == 1 and "NOT_FOUND" in refused.stderr
    listed = subprocess.run(cli + ["trial", "list", "--limit", "1"], capture_output=True, text=True, env=package_env())
    assert listed.returncode == 0 and json.loads(listed.stdout)[0]["state"] == "finished"
    gone = subprocess.run([sys.executable, "-m", "vemx", "--server", "127.0.0.1:1", "status"], capture_output=True, text=True, env=package_env())
    assert gone.returncode == 3 and "cannot connect" in gone.stderr
