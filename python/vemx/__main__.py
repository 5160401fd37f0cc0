"""python3 -m vemx: every request of vemx-server's protocol from the command line, each answer as JSON.

    python3 -m vemx [--server HOST:PORT] [--token-file FILE] [--tls [--ca FILE]] COMMAND ...
      status
      run --world eight_rooms --condition frontier --seed 1 --minutes 2 --out DIR [--record]
      trial start [--world W --condition C --seed S --minutes M --model M --set NAME=VALUE ... --watch] | list | stop ID | watch ID
      report ID --out DIR [--recording]
      model list | upload FILE [--manifest FILE.json] [--tag T] | download MODEL --out FILE | tag MODEL TAG | swap MODEL [--role R] [--trial ID]
      memory create NAME --from MODEL | list | history NAME | snapshot NAME --tag T | reset NAME --to VERSION|MODEL | delete NAME

`run` starts a trial, streams its SSIM and events until it ends, then downloads its report (report.json,
map.png, map.pgm, map.yaml and, with --record, recording.mcap) into DIR.
Exit codes: 0 ok, 1 the server refused (its error code printed), 2 usage, 3 the connection failed.
"""
import argparse
import json
import ssl
import sys

from google.protobuf import json_format

from .client import DEFAULT_SERVER, Client, parse_server, read_token_file
from .errors import TransferError, VemxError


def as_json(message):
    return json_format.MessageToDict(message, preserving_proto_field_name=True, including_default_value_fields=True)


def emit(value):
    print(json.dumps(value), flush=True)


def settings(pairs):
    options = {}
    for pair in pairs:
        name, eq, value = pair.partition("=")
        if not eq or not name:
            raise SystemExit(f"--set: '{pair}' is not NAME=VALUE")
        options[name] = value
    return options


def start_arguments(args):
    start = {"world": args.world or ("building" if args.robot == "ros2" else "eight_rooms"), "condition": args.condition, "seed": args.seed,
             "minutes": args.minutes, "model": args.model, "options": settings(args.set), "robot": args.robot, "domain": args.domain,
             "ros_namespace": args.namespace, "memory": args.memory}
    if args.rooms:
        with open(args.rooms, encoding="utf-8") as f:
            start["rooms_yaml"] = f.read()
    if getattr(args, "record", False):
        start["options"]["record"] = "true"
    return start


def print_event(event):
    body = event.WhichOneof("body")
    if body == "ssim":
        print(f"  {event.t_s:7.1f} s  ssim {event.ssim.ssim:.4f}", flush=True)
    elif body == "room" and event.room.what == event.room.EXPLORED:
        print(f"  {event.t_s:7.1f} s  explored {event.room.room_id} ({event.room.kind})", flush=True)
    elif body == "end":
        print(f"  trial ended: {event.end.reason} ({event.end.state})", flush=True)


def cmd_status(client, args):
    s = client.status()
    emit({"server_version": s.server_version, "uptime_s": s.uptime_s, "trials_running": s.trials_running, "trials_queued": s.trials_queued,
          "trials_ended": s.trials_ended, "workers": s.workers, "queue_capacity": s.queue_capacity, "worlds": list(s.worlds),
          "conditions": list(s.conditions), "models": [m.id for m in s.models]})


def cmd_run(client, args):
    started, events = client.start_and_watch(ssim=True, **start_arguments(args))
    print(f"trial {started.trial_id} started", flush=True)
    samples = 0
    for event in events:
        samples += event.WhichOneof("body") == "ssim"
        print_event(event)
    files = client.download_report(started.trial_id, args.out, recording=args.record)
    summary = files.report()["summary"]
    print(f"report: {summary['rooms_explored']} rooms explored ({summary['anomaly_rooms_explored']} anomalous), {samples} SSIM samples; "
          f"wrote {', '.join(sorted(files.paths))} to {args.out}")


def cmd_trial(client, args):
    if args.trial_command == "start":
        if args.watch:
            started, events = client.start_and_watch(**start_arguments(args))
            emit(as_json(started))
            for event in events:
                emit(as_json(event))
        else:
            emit(as_json(client.start_trial(**start_arguments(args))))
    elif args.trial_command == "list":
        emit([as_json(t) for t in client.list_trials(args.limit)])
    elif args.trial_command == "stop":
        emit({"trial_id": args.id, "state": client.stop_trial(args.id)})
    else:
        for event in client.watch(args.id, pose=args.pose, maps=args.maps, frames=args.frames):
            emit(as_json(event))


def cmd_report(client, args):
    files = client.download_report(args.id, args.out, recording=args.recording)
    emit({"trial_id": args.id, "files": {name: str(path) for name, path in files.paths.items()}})


def cmd_model(client, args):
    if args.model_command == "list":
        emit([as_json(m) for m in client.list_models()])
    elif args.model_command == "upload":
        def progress(sent, total):
            print(f"\r  {sent} of {total} bytes", end="" if sent < total else "\n", file=sys.stderr, flush=True)
        emit(as_json(client.upload_model(args.file, args.manifest, args.tag, progress=progress)))
    elif args.model_command == "download":
        emit(as_json(client.download_model(args.model, args.out)))
    elif args.model_command == "tag":
        emit(as_json(client.tag_model(args.model, args.tag)))
    else:
        emit(as_json(client.swap_model(args.model, args.role, args.trial)))


def cmd_memory(client, args):
    c = args.memory_command
    if c == "create":
        emit(as_json(client.create_memory(args.name, args.from_model)))
    elif c == "list":
        emit([as_json(m) for m in client.list_memories()])
    elif c == "history":
        emit([as_json(v) for v in client.memory_history(args.name)])
    elif c == "snapshot":
        emit(as_json(client.snapshot_memory(args.name, args.tag)))
    elif c == "reset":
        emit(as_json(client.reset_memory(args.name, args.to)))
    else:
        emit({"deleted": client.delete_memory(args.name)})


def add_trial_options(parser):
    parser.add_argument("--world", help="a shipped world (default eight_rooms); for ros2 a label (default building)")
    parser.add_argument("--condition", default="frontier")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--minutes", type=float, default=2.0)
    parser.add_argument("--model", default="", help="a model's tag or id (default: the condition's role tag)")
    parser.add_argument("--robot", default="sim", help="sim (default) or ros2: a ROS 2 robot over DDS")
    parser.add_argument("--domain", type=int, help="ros2: the robot's DDS domain (default: the server's)")
    parser.add_argument("--namespace", default="", help="ros2: the robot's namespace")
    parser.add_argument("--rooms", help="ros2: a rooms file (YAML) for the report's rooms")
    parser.add_argument("--set", action="append", default=[], help="a trial setting NAME=VALUE (robot.NAME for a ros2 robot's)")
    parser.add_argument("--memory", default="", help="attach to a server memory (lstm-learning, lstm-inference)")


def parser():
    p = argparse.ArgumentParser(prog="python3 -m vemx", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--server", default=DEFAULT_SERVER, help=f"HOST:PORT (default {DEFAULT_SERVER})")
    p.add_argument("--token-file", help="file whose first line is the server's token")
    p.add_argument("--tls", action="store_true", help="speak TLS to a server started with --tls-cert")
    p.add_argument("--ca", help="PEM file of the CA certificates TLS trusts (implies --tls; default: the system's)")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("status", help="the server's status")
    run = sub.add_parser("run", help="start a trial, stream its SSIM, download its report")
    add_trial_options(run)
    run.add_argument("--out", required=True, help="folder for report.json, map.png, map.pgm and map.yaml")
    run.add_argument("--record", action="store_true", help="record the trial (MCAP) and download recording.mcap too")
    trial = sub.add_parser("trial", help="start, list, stop and watch trials").add_subparsers(dest="trial_command", required=True)
    start = trial.add_parser("start")
    add_trial_options(start)
    start.add_argument("--watch", action="store_true", help="then every event of the trial, one JSON line each, to its end")
    trial.add_parser("list").add_argument("--limit", type=int, default=0)
    trial.add_parser("stop").add_argument("id")
    watch = trial.add_parser("watch")
    watch.add_argument("id")
    for name in ("pose", "maps", "frames"):
        watch.add_argument(f"--{name}", action="store_true", help=f"the {name.upper()} stream too")
    report = sub.add_parser("report", help="download a trial's report files, checked against their SHA-256")
    report.add_argument("id")
    report.add_argument("--out", required=True)
    report.add_argument("--recording", action="store_true", help="recording.mcap too")
    model = sub.add_parser("model", help="the model store").add_subparsers(dest="model_command", required=True)
    model.add_parser("list")
    upload = model.add_parser("upload")
    upload.add_argument("file")
    upload.add_argument("--manifest", help="its manifest (default FILE.json)")
    upload.add_argument("--tag", default="")
    download = model.add_parser("download")
    download.add_argument("model")
    download.add_argument("--out", required=True)
    tag = model.add_parser("tag")
    tag.add_argument("model")
    tag.add_argument("tag")
    swap = model.add_parser("swap")
    swap.add_argument("model")
    swap.add_argument("--role", default="")
    swap.add_argument("--trial", default="")
    memory = sub.add_parser("memory", help="the server's named memories").add_subparsers(dest="memory_command", required=True)
    create = memory.add_parser("create")
    create.add_argument("name")
    create.add_argument("--from", dest="from_model", required=True, help="a model's tag or id")
    memory.add_parser("list")
    for name in ("history", "snapshot", "reset", "delete"):
        command = memory.add_parser(name)
        command.add_argument("name")
        if name == "snapshot":
            command.add_argument("--tag", required=True)
        if name == "reset":
            command.add_argument("--to", required=True, help="a version (3 or v3) or a model's tag or id")
    return p


def main(argv=None):
    p = parser()
    args = p.parse_args(argv)
    try:
        parse_server(args.server)
    except ValueError as e:
        p.error(f"--{e}")
    try:
        token = read_token_file(args.token_file) if args.token_file else None
    except OSError as e:
        p.error(f"--token-file: {e}")
    try:
        client = Client(args.server, token=token, tls=args.tls, ca_file=args.ca)
    except VemxError as e:
        print(f"vemx: the server refused: {e}", file=sys.stderr)
        return 1
    except ssl.SSLError as e:
        hint = " (the server's port speaks plain TCP, not TLS)" if "WRONG_VERSION_NUMBER" in str(e) else ""
        print(f"vemx: TLS with {args.server} failed: {e}{hint}", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"vemx: cannot connect to {args.server}: {e}", file=sys.stderr)
        return 3
    commands = {"status": cmd_status, "run": cmd_run, "trial": cmd_trial, "report": cmd_report, "model": cmd_model, "memory": cmd_memory}
    with client:
        try:
            commands[args.command](client, args)
        except VemxError as e:
            print(f"vemx: the server refused: {e}", file=sys.stderr)
            return 1
        except (TransferError, OSError) as e:
            print(f"vemx: connection failed: {e}", file=sys.stderr)
            return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
