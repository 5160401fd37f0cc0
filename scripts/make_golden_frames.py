#!/usr/bin/env python3
"""Golden frames of the vemx protocol, encoded by Python's protobuf (the peer of the C++ codec).

    make_golden_frames.py PB2_DIR OUT_DIR          write OUT_DIR/NAME.hex (4-byte length + envelope, hex)
    make_golden_frames.py PB2_DIR OUT_DIR --check  exit 1 unless the files hold exactly these frames

tests/proto/proto_test.cpp encodes the same messages in C++ and compares them byte for byte with these
files, and decodes the files back.
"""
import os
import struct
import sys

sys.path.insert(0, sys.argv[1])
import vemx_pb2 as pb  # noqa: E402


def frames():
    hello = pb.Envelope(request_id=1)
    hello.hello.versions.append(pb.PROTOCOL_VERSION_1)
    hello.hello.token = "secret"
    hello.hello.client = "golden"

    start = pb.Envelope(request_id=7)
    start.start_trial.world = "eight_rooms"
    start.start_trial.condition = "frontier"
    start.start_trial.seed = 42
    start.start_trial.minutes = 12.0

    event = pb.Envelope(request_id=3)
    event.event.trial_id = "t000001"
    event.event.tick = 10
    event.event.t_s = 1.0
    event.event.dropped = 2
    event.event.ssim.ssim = 0.875

    error = pb.Envelope(request_id=9)
    error.error.code = pb.NOT_FOUND
    error.error.message = "trial_id: no trial 'x'"

    grid = pb.Envelope(request_id=4)
    grid.event.trial_id = "t000002"
    grid.event.map.width = 3
    grid.event.map.height = 2
    grid.event.map.resolution_m = 0.05
    grid.event.map.origin_x = -1.5
    grid.event.map.origin_y = 2.25
    # cells -1 -1 0 0 0 100: runs (2, -1) (3, 0) (1, 100)
    grid.event.map.cells_rle = bytes([2, 0xFF, 3, 0x00, 1, 100])

    return {"hello": hello, "start_trial": start, "event_ssim": event, "error": error, "event_map": grid}


def encode(envelope):
    payload = envelope.SerializeToString()
    return struct.pack(">I", len(payload)) + payload


def main():
    out_dir = sys.argv[2]
    check = "--check" in sys.argv[3:]
    bad = 0
    for name, envelope in frames().items():
        text = encode(envelope).hex() + "\n"
        path = os.path.join(out_dir, name + ".hex")
        if check:
            with open(path) as f:
                if f.read() != text:
                    print(f"{path}: differs from what Python's protobuf encodes")
                    bad += 1
        else:
            with open(path, "w") as f:
                f.write(text)
    if check:
        print(f"{len(frames()) - bad} of {len(frames())} golden frames match Python's encoding")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
