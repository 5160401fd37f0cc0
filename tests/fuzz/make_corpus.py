#!/usr/bin/env python3
"""Seed corpora of the libFuzzer targets, from the golden frames and the shipped files.

    make_corpus.py PB2_DIR REPO OUT     writes OUT/<target>/<seed> for every target of tests/fuzz
"""
import os
import struct
import sys


def write(out, target, name, data):
    os.makedirs(os.path.join(out, target), exist_ok=True)
    with open(os.path.join(out, target, name), "wb") as f:
        f.write(data)


def frame(envelope):
    payload = envelope.SerializeToString()
    return struct.pack(">I", len(payload)) + payload


def requests(pb2):
    """One Envelope per request the handler knows, each valid as the manual describes it."""
    def e(rid, fill):
        env = pb2.Envelope()
        env.request_id = rid
        fill(env)
        return env
    manifest = '{"format_version":1,"architecture":"convlstm","hyperparameters":{},"input_size":64,' \
               '"training_world":"x","steps":1,"final_ssim":0.5,"parent":"","created_utc":"","command":""}'
    return {
        "status": e(2, lambda x: x.status_request.SetInParent()),
        "start_trial": e(3, lambda x: (setattr(x.start_trial, "world", "eight_rooms"), setattr(x.start_trial, "condition", "frontier"),
                                       setattr(x.start_trial, "seed", 1), setattr(x.start_trial, "minutes", 0.01))),
        "list_trials": e(4, lambda x: setattr(x.list_trials, "limit", 5)),
        "stop_trial": e(5, lambda x: setattr(x.stop_trial, "trial_id", "t000001")),
        "subscribe": e(6, lambda x: (x.subscribe.streams.append(pb2.POSE), setattr(x.subscribe, "trial_id", "t000001"))),
        "unsubscribe": e(7, lambda x: setattr(x.unsubscribe, "subscription_id", 1)),
        "get_report": e(8, lambda x: (setattr(x.get_report, "trial_id", "t000001"), setattr(x.get_report, "include_files", True))),
        "list_models": e(9, lambda x: x.list_models.SetInParent()),
        "download_model": e(10, lambda x: setattr(x.download_model, "model", "baseline-convlstm")),
        "tag_model": e(11, lambda x: (setattr(x.tag_model, "model", "baseline-vae"), setattr(x.tag_model, "tag", "mine"))),
        "swap_model": e(12, lambda x: (setattr(x.swap_model, "model", "baseline-convlstm"), setattr(x.swap_model, "role", "baseline-convlstm"))),
        "upload_model": e(13, lambda x: (setattr(x.upload_model, "size", 3), setattr(x.upload_model, "sha256", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"),
                                         setattr(x.upload_model, "manifest_json", manifest))),
        "upload_chunk": e(14, lambda x: (setattr(x.upload_chunk, "upload_id", 1), setattr(x.upload_chunk, "data", b"abc"), setattr(x.upload_chunk, "last", True))),
        "create_memory": e(15, lambda x: (setattr(x.create_memory, "name", "lab"), setattr(x.create_memory, "from", "baseline-convlstm"))),
        "list_memories": e(16, lambda x: x.list_memories.SetInParent()),
        "memory_history": e(17, lambda x: setattr(x.get_memory_history, "name", "lab")),
        "snapshot_memory": e(18, lambda x: (setattr(x.snapshot_memory, "name", "lab"), setattr(x.snapshot_memory, "tag", "snap"))),
        "reset_memory": e(19, lambda x: (setattr(x.reset_memory, "name", "lab"), setattr(x.reset_memory, "to", "1"))),
        "delete_memory": e(20, lambda x: setattr(x.delete_memory, "name", "lab")),
    }


def main():
    pb2_dir, repo, out = sys.argv[1:4]
    sys.path.insert(0, pb2_dir)
    import vemx_pb2 as pb2
    golden = os.path.join(repo, "tests", "proto", "golden")
    frames = [bytes.fromhex(open(os.path.join(golden, f)).read().strip()) for f in sorted(os.listdir(golden))]
    for i, f in enumerate(frames):
        write(out, "frame_decoder", f"golden{i}", bytes([i]) + f)
    write(out, "frame_decoder", "all", b"\x03" + b"".join(frames) + b"\x00\x00\x00\x00")
    reqs = requests(pb2)
    for name, env in reqs.items():
        payload = env.SerializeToString()
        write(out, "request_handler", name, b"\x01" + struct.pack(">H", len(payload)) + payload)
        write(out, "frame_decoder", name, b"\x01" + frame(env))
    session = b"".join(struct.pack(">H", len(p)) + p for p in (reqs[n].SerializeToString() for n in
                       ("upload_model", "upload_chunk", "create_memory", "memory_history", "snapshot_memory", "start_trial", "list_trials")))
    write(out, "request_handler", "session", b"\x01" + session)
    write(out, "map_rle", "runs", struct.pack(">H", 12) + bytes([5, 0, 3, 100, 4, 0xff]))
    write(out, "map_rle", "one", struct.pack(">H", 1) + bytes([1, 0]))
    worlds = os.path.join(repo, "sim_backend", "worlds")
    for f in sorted(os.listdir(worlds)):
        write(out, "world_file", f, open(os.path.join(worlds, f), "rb").read())
    write(out, "rooms_file", "two", b"rooms:\n  - id: a\n    kind: vegetation\n    polygon: [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
                                    b"  - id: b\n    polygon: [[4, 0], [8, 0], [6, 3]]\n")
    defaults = os.path.join(repo, "model_store", "defaults")
    for f in sorted(os.listdir(defaults)):
        if f.endswith(".json"):
            write(out, "manifest", f, open(os.path.join(defaults, f), "rb").read())


if __name__ == "__main__":
    main()
