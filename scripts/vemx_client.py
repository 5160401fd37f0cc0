#!/usr/bin/env python3
"""A Python client of vemx-server, on the module protoc generates from proto/vemx.proto.

    scripts/vemx_client.py [--server HOST:PORT] [--token-file FILE] [--tls [--ca FILE]] status
    scripts/vemx_client.py [...] run --world eight_rooms --condition frontier --seed 1 --minutes 2 --out DIR
    scripts/vemx_client.py [...] memory create NAME --from MODEL | list | history NAME | snapshot NAME --tag T |
                                 reset NAME --to VERSION|MODEL | delete NAME

`run` starts a trial, streams its SSIM and events until it ends, then fetches its report (report.json and
map.png into DIR). The generated module is looked up in --pb2-dir, $VEMX_PB2_DIR or build/proto/python.
Exit codes: 0 ok, 1 the server refused (its error code printed), 2 usage, 3 connection failed.
"""
import argparse
import hashlib
import json
import os
import socket
import ssl
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def load_pb2(directory):
    for d in [directory, os.environ.get("VEMX_PB2_DIR"), os.path.join(HERE, "..", "build", "proto", "python")]:
        if d and os.path.exists(os.path.join(d, "vemx_pb2.py")):
            sys.path.insert(0, d)
            import vemx_pb2  # noqa: E402
            return vemx_pb2
    sys.exit("vemx_client: vemx_pb2.py not found (build the project, or give --pb2-dir)")


class RemoteError(Exception):
    def __init__(self, pb2, error):
        # A code newer than this module's vemx_pb2 is shown by number rather than lost.
        name = pb2.ErrorCode.Name(error.code) if error.code in pb2.ErrorCode.values() else f"error code {error.code}"
        super().__init__(f"{name}: {error.message}")
        self.code = error.code


class Client:
    """One connection: a blocking request/answer API plus a generator over stream events."""

    def __init__(self, pb2, host, port, token="", timeout=30.0, tls=False, ca_file=None):
        """With `tls` (or a `ca_file`) the connection speaks TLS; the server's certificate must chain to
        `ca_file` (default: the system's CAs) and name `host`."""
        self.pb2 = pb2
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if tls or ca_file:
            context = ssl.create_default_context(cafile=ca_file)
            context.minimum_version = ssl.TLSVersion.TLSv1_2
            self.sock = context.wrap_socket(self.sock, server_hostname=host)
        self.next_id = 1
        self.pending_events = []
        hello = pb2.Envelope()
        hello.hello.versions.append(pb2.PROTOCOL_VERSION_1)
        hello.hello.token = token
        hello.hello.client = "vemx_client.py"
        self.welcome = self.call(hello).welcome

    def send(self, envelope):
        envelope.request_id = self.next_id
        self.next_id += 1
        payload = envelope.SerializeToString()
        self.sock.sendall(struct.pack(">I", len(payload)) + payload)
        return envelope.request_id

    def _read_exact(self, n):
        data = bytearray()
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("the server closed the connection")
            data += chunk
        return bytes(data)

    def receive(self):
        (length,) = struct.unpack(">I", self._read_exact(4))
        envelope = self.pb2.Envelope()
        envelope.ParseFromString(self._read_exact(length))
        return envelope

    def answer(self, request_id):
        """The next message answering `request_id`; stream events met on the way are kept for events()."""
        while True:
            envelope = self.receive()
            if envelope.WhichOneof("body") == "event":
                self.pending_events.append(envelope)
                continue
            if envelope.request_id != request_id and envelope.request_id != 0:
                continue
            if envelope.WhichOneof("body") == "error":
                raise RemoteError(self.pb2, envelope.error)
            return envelope

    def call(self, envelope):
        return self.answer(self.send(envelope))

    def events(self):
        while True:
            while self.pending_events:
                yield self.pending_events.pop(0).event
            envelope = self.receive()
            if envelope.WhichOneof("body") == "event":
                yield envelope.event
            elif envelope.WhichOneof("body") == "error":
                raise RemoteError(self.pb2, envelope.error)

    def receive_files(self, request_id, names):
        files = {name: bytearray() for name in names}
        done = set()
        while len(done) < len(names):
            chunk = self.answer(request_id).file_chunk
            if chunk.offset != len(files[chunk.name]):
                raise ConnectionError(f"{chunk.name}: a chunk at {chunk.offset}, expected {len(files[chunk.name])}")
            files[chunk.name] += chunk.data
            if chunk.last:
                done.add(chunk.name)
        return {name: bytes(data) for name, data in files.items()}


def cmd_status(client, args):
    e = client.pb2.Envelope()
    e.status_request.SetInParent()
    s = client.call(e).status
    print(json.dumps({"server_version": s.server_version, "uptime_s": s.uptime_s, "trials_running": s.trials_running,
                      "trials_queued": s.trials_queued, "workers": s.workers, "models": [m.id for m in s.models]}))
    return 0


def cmd_run(client, args):
    pb2 = client.pb2
    # Subscribe to every trial first, so that not even the first events of a short trial are missed.
    sub = pb2.Envelope()
    sub.subscribe.streams.extend([pb2.SSIM, pb2.EVENTS])
    client.call(sub)
    start = pb2.Envelope()
    start.start_trial.world = args.world or ("building" if args.robot == "ros2" else "eight_rooms")
    start.start_trial.condition = args.condition
    start.start_trial.seed = args.seed
    start.start_trial.minutes = args.minutes
    start.start_trial.robot = args.robot
    start.start_trial.memory = args.memory
    if args.domain is not None:
        start.start_trial.domain = args.domain
    start.start_trial.ros_namespace = args.namespace
    if args.rooms:
        with open(args.rooms) as f:
            start.start_trial.rooms_yaml = f.read()
    for setting in args.set:
        name, eq, value = setting.partition("=")
        if not eq or not name:
            raise SystemExit(f"--set: '{setting}' is not NAME=VALUE")
        start.start_trial.options[name] = value
    if args.record:
        start.start_trial.options["record"] = "true"
    trial_id = client.call(start).trial_started.trial_id
    print(f"trial {trial_id} started", flush=True)
    ssim = []
    for event in client.events():
        if event.trial_id != trial_id:
            continue
        kind = event.WhichOneof("body")
        if kind == "ssim":
            ssim.append(event.ssim.ssim)
            print(f"  {event.t_s:7.1f} s  ssim {event.ssim.ssim:.4f}", flush=True)
        elif kind == "room" and event.room.what == pb2.RoomChange.EXPLORED:
            print(f"  {event.t_s:7.1f} s  explored {event.room.room_id} ({event.room.kind})", flush=True)
        elif kind == "end":
            print(f"  trial ended: {event.end.reason} ({event.end.state})", flush=True)
            break
    get = pb2.Envelope()
    get.get_report.trial_id = trial_id
    get.get_report.include_files = True
    get.get_report.include_recording = args.record
    request_id = client.send(get)
    header = client.answer(request_id).report_header
    files = client.receive_files(request_id, [f.name for f in header.files])
    for f in header.files:
        if hashlib.sha256(files[f.name]).hexdigest() != f.sha256:
            raise ConnectionError(f"{f.name}: its bytes do not match the sha256 in the header")
    os.makedirs(args.out, exist_ok=True)
    for name, data in files.items():
        with open(os.path.join(args.out, name), "wb") as out:
            out.write(data)
    report = json.loads(files["report.json"])
    summary = report["summary"]
    print(f"report: {summary['rooms_explored']} rooms explored ({summary['anomaly_rooms_explored']} anomalous), "
          f"{len(ssim)} SSIM samples; wrote {', '.join(sorted(files))} to {args.out}")
    return 0


def version_dict(v):
    return {"memory": v.memory, "version": v.version, "model_id": v.model_id, "parent_model_id": v.parent_model_id,
            "reason": v.reason, "trial_id": v.trial_id, "steps": v.steps, "clips_learned": v.clips_learned,
            "held_out_ssim": v.held_out_ssim if v.HasField("held_out_ssim") else None, "created_utc": v.created_utc}


def memory_dict(m):
    return {"name": m.name, "architecture": m.architecture, "created_utc": m.created_utc, "current": version_dict(m.current),
            "learning_trial": m.learning_trial, "inference_trials": list(m.inference_trials)}


def cmd_memory(client, args):
    """Each memory command prints its answer as one line of JSON."""
    e = client.pb2.Envelope()
    if args.memory_command == "create":
        e.create_memory.name = args.name
        setattr(e.create_memory, "from", args.from_model)  # `from` is a Python keyword
        out = memory_dict(client.call(e).memory_created.memory)
    elif args.memory_command == "list":
        e.list_memories.SetInParent()
        out = [memory_dict(m) for m in client.call(e).memory_list.memories]
    elif args.memory_command == "history":
        e.get_memory_history.name = args.name
        out = [version_dict(v) for v in client.call(e).memory_history.versions]
    elif args.memory_command == "snapshot":
        e.snapshot_memory.name, e.snapshot_memory.tag = args.name, args.tag
        out = version_dict(client.call(e).memory_snapshotted.version)
    elif args.memory_command == "reset":
        e.reset_memory.name, e.reset_memory.to = args.name, args.to
        out = version_dict(client.call(e).memory_reset.version)
    else:
        e.delete_memory.name = args.name
        out = {"deleted": client.call(e).memory_deleted.name}
    print(json.dumps(out))
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--server", default="127.0.0.1:7878", help="HOST:PORT (default 127.0.0.1:7878)")
    parser.add_argument("--token-file", help="file whose first line is the server's token")
    parser.add_argument("--tls", action="store_true", help="speak TLS to a server started with --tls-cert")
    parser.add_argument("--ca", help="PEM file of the CA certificates TLS trusts (implies --tls; default: the system's)")
    parser.add_argument("--pb2-dir", help="directory holding vemx_pb2.py")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("status", help="the server's status as JSON")
    run = sub.add_parser("run", help="start a trial, stream its SSIM, fetch its report")
    run.add_argument("--world", help="a shipped world (default eight_rooms); for ros2 a label (default building)")
    run.add_argument("--condition", default="frontier")
    run.add_argument("--seed", type=int, default=1)
    run.add_argument("--minutes", type=float, default=2.0)
    run.add_argument("--out", required=True, help="folder for report.json, map.png, and map.pgm + map.yaml (Nav2's map_server)")
    # The robot kinds of common/include/vemx/common/robot_kinds.hpp (kRobotKinds), written again: Python cannot include it.
    run.add_argument("--robot", default="sim", choices=["sim", "ros2"], help="sim (default) or ros2: a ROS 2 robot over DDS")
    run.add_argument("--domain", type=int, help="ros2: the robot's DDS domain (default: the server's)")
    run.add_argument("--namespace", default="", help="ros2: the robot's namespace")
    run.add_argument("--rooms", help="ros2: a rooms file (YAML) for the report's rooms")
    run.add_argument("--set", action="append", default=[], help="a trial setting NAME=VALUE (robot.NAME for a ros2 robot's)")
    run.add_argument("--memory", default="", help="attach to a server memory (lstm-learning, lstm-inference)")
    run.add_argument("--record", action="store_true", help="record the trial (MCAP of ROS 2 topics) and write recording.mcap into --out")
    memory = sub.add_parser("memory", help="the server's named memories (each answer as JSON)")
    msub = memory.add_subparsers(dest="memory_command", required=True)
    create = msub.add_parser("create")
    create.add_argument("name")
    create.add_argument("--from", dest="from_model", required=True, help="a model's tag or id")
    msub.add_parser("list")
    for name in ("history", "snapshot", "reset", "delete"):
        command = msub.add_parser(name)
        command.add_argument("name")
        if name == "snapshot":
            command.add_argument("--tag", required=True)
        if name == "reset":
            command.add_argument("--to", required=True, help="a version (3 or v3) or a model's tag or id")
    args = parser.parse_args()
    host, _, port = args.server.rpartition(":")
    if not host or not port.isdigit():
        parser.error("--server: expected HOST:PORT")
    pb2 = load_pb2(args.pb2_dir)
    token = ""
    if args.token_file:
        try:
            with open(args.token_file) as f:
                token = f.readline().rstrip()
        except OSError as e:
            parser.error(f"--token-file: {e}")
    try:
        client = Client(pb2, host.strip("[]"), int(port), token, tls=args.tls, ca_file=args.ca)
    except RemoteError as e:
        print(f"vemx_client: the server refused: {e}", file=sys.stderr)
        return 1
    except ssl.SSLError as e:
        hint = " (the server's port speaks plain TCP, not TLS)" if "WRONG_VERSION_NUMBER" in str(e) else ""
        print(f"vemx_client: TLS with {args.server} failed: {e}{hint}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"vemx_client: cannot connect to {args.server}: {e}", file=sys.stderr)
        return 3
    try:
        return {"status": cmd_status, "run": cmd_run, "memory": cmd_memory}[args.command](client, args)
    except RemoteError as e:
        print(f"vemx_client: the server refused: {e}", file=sys.stderr)
        return 1
    except (ConnectionError, OSError) as e:
        print(f"vemx_client: connection failed: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
