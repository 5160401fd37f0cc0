"""The Python client of vemx-server, an exploration service for mobile robots driven by visual episodic memory.

    import vemx
    with vemx.Client("127.0.0.1:7878", token_file="/etc/vemx/token") as client:
        started, events = client.start_and_watch(world="eight_rooms", condition="lstm-inference", seed=1, minutes=2)
        for event in events:
            if event.WhichOneof("body") == "ssim":
                print(event.t_s, event.ssim.ssim)
        report = client.download_report(started.trial_id, "out").report()

Every request of the protocol (proto/PROTOCOL.md, installed with vemx in /usr/share/doc/vemx) is a method of
Client; results are its protobuf messages (vemx.wire); refusals raise the VemxError subclass of their code
(vemx.errors). `python3 -m vemx --help` is the same as a command line.
"""
from . import vemx_pb2 as wire
from .client import DEFAULT_SERVER, STREAMS, Client, ReportFiles, __version__, parse_server, read_token_file
from .errors import (AlreadyExists, ChecksumMismatch, ConnectionClosed, FailedPrecondition, FrameTooLarge, HelloRequired, IdleTimeout,
                     IncompatibleModel, Internal, InvalidArgument, NotAnEnvelope, NotFound, QueueFull, ShuttingDown, TlsRequired,
                     TransferError, TruncatedFrame, Unauthenticated, UnknownMessage, VemxError, VersionMismatch)

__all__ = ["Client", "ReportFiles", "DEFAULT_SERVER", "STREAMS", "parse_server", "read_token_file", "wire", "__version__", "VemxError",
           "TransferError", "ConnectionClosed", "TruncatedFrame", "FrameTooLarge", "NotAnEnvelope", "UnknownMessage", "VersionMismatch",
           "HelloRequired", "Unauthenticated", "InvalidArgument", "NotFound", "ChecksumMismatch", "IncompatibleModel", "QueueFull",
           "FailedPrecondition", "ShuttingDown", "Internal", "AlreadyExists", "TlsRequired", "IdleTimeout"]
