"""One connection to vemx-server: a method per request of PROTOCOL.md §5, streams as iterators, files to paths.

Results are the protocol's own protobuf messages (module `vemx.wire`, generated from proto/vemx.proto): their
fields are the manual's. Refusals raise the VemxError subclass of their code (vemx.errors).
"""
import collections
import hashlib
import json
import os
import pathlib
import socket
import ssl
import struct
import tempfile
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Tuple, Union

from . import vemx_pb2 as wire
from .errors import ConnectionClosed, TransferError, error_from

__version__ = "0.1.0"
DEFAULT_SERVER = "127.0.0.1:7878"

# The streams of Subscribe by the names watch() takes them (§6.1).
STREAMS = {"ssim": wire.SSIM, "pose": wire.POSE, "events": wire.EVENTS, "maps": wire.MAP, "frames": wire.FRAMES, "memory": wire.MEMORY}
# The TrialEvent bodies each stream carries (§6.2).
_BODIES = {wire.SSIM: {"ssim"}, wire.POSE: {"pose"}, wire.EVENTS: {"room", "goal", "coverage", "bumps", "model_swap", "end"},
           wire.MAP: {"map"}, wire.FRAMES: {"frames"}, wire.MEMORY: {"memory_version"}}
_ENDED = {"finished", "stopped", "interrupted", "failed", "cancelled"}

PathLike = Union[str, os.PathLike]


def parse_server(server: str) -> Tuple[str, int]:
    """("127.0.0.1", 7878) from "127.0.0.1:7878"; "[::1]:7878" for IPv6. ValueError naming the field otherwise."""
    host, colon, port = server.rpartition(":")
    if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"server: '{server}' is not HOST:PORT")
    return host.strip("[]"), int(port)


def read_token_file(path: PathLike) -> str:
    """The token a token file holds: its first line, without trailing white space (as `vemx --token-file`)."""
    with open(path, encoding="utf-8") as f:
        return f.readline().rstrip()


@dataclass
class ReportFiles:
    """What download_report() wrote: the ReportHeader and each file's path, by its name ("report.json")."""

    header: "wire.ReportHeader"
    paths: Dict[str, pathlib.Path] = field(default_factory=dict)

    def report(self) -> dict:
        """report.json, parsed (schema: explorer/report.schema.json)."""
        return json.loads(self.paths["report.json"].read_text(encoding="utf-8"))


class Client:
    """One connection. Not thread-safe: use one Client per thread.

    >>> with vemx.Client("127.0.0.1:7878", token_file="/etc/vemx/token") as client:
    ...     started = client.start_trial(world="eight_rooms", condition="lstm-inference", seed=1, minutes=2)
    """

    def __init__(self, server: str = DEFAULT_SERVER, *, token: Optional[str] = None, token_file: Optional[PathLike] = None,
                 tls: bool = False, ca_file: Optional[PathLike] = None, timeout: Optional[float] = 60.0,
                 client_name: str = f"vemx-python {__version__}"):
        """Connects and says Hello (§3). `token` or `token_file` (its first line) authenticates (§4). With `tls` (or
        a `ca_file`) the connection speaks TLS, and the server's certificate must chain to `ca_file` (default: the
        system's CAs) and name the host. `timeout` bounds each wait for the server, in seconds (None: no bound).
        Raises OSError (ssl.SSLError) when it cannot connect, VersionMismatch and the like when the server refuses."""
        host, port = parse_server(server)
        if token_file is not None:
            token = read_token_file(token_file)
        self.server = server
        sock = socket.create_connection((host, port), timeout=timeout)
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if tls or ca_file:
                context = ssl.create_default_context(cafile=os.fspath(ca_file) if ca_file else None)
                context.minimum_version = ssl.TLSVersion.TLSv1_2
                sock = context.wrap_socket(sock, server_hostname=host)
        except BaseException:
            sock.close()
            raise
        self._sock = sock
        self._next_id = 1
        self._pending: collections.deque = collections.deque()  # stream events met while waiting for an answer
        self._subscriptions: Dict[int, int] = {}  # subscription id -> the request id its events carry
        hello = wire.Envelope()
        hello.hello.versions.append(wire.PROTOCOL_VERSION_1)
        hello.hello.token = token or ""
        hello.hello.client = client_name
        try:
            self.welcome: wire.Welcome = self._call(hello).welcome
        except BaseException:
            self.close()
            raise

    # ---- the connection ----------------------------------------------------------------------------

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _send(self, envelope: "wire.Envelope") -> int:
        envelope.request_id = self._next_id
        self._next_id += 1
        payload = envelope.SerializeToString()
        self._sock.sendall(struct.pack(">I", len(payload)) + payload)
        return envelope.request_id

    def _read_exact(self, n: int) -> bytes:
        data = bytearray()
        while len(data) < n:
            chunk = self._sock.recv(n - len(data))
            if not chunk:
                raise ConnectionClosed("the server closed the connection")
            data += chunk
        return bytes(data)

    def _receive(self) -> "wire.Envelope":
        (length,) = struct.unpack(">I", self._read_exact(4))
        envelope = wire.Envelope()
        envelope.ParseFromString(self._read_exact(length))
        return envelope

    def _answer(self, request_ids: Iterable[int]) -> "wire.Envelope":
        """The next message for one of `request_ids` (an Error for any of them raises, as does one with id 0,
        which the server sends before it closes the connection); stream events met on the way are kept."""
        ids = set(request_ids)
        while True:
            envelope = self._receive()
            body = envelope.WhichOneof("body")
            if body == "event":
                self._pending.append(envelope)
            elif body == "error" and (envelope.request_id in ids or envelope.request_id == 0):
                raise error_from(envelope.error)
            elif envelope.request_id in ids:
                return envelope

    def _call(self, envelope: "wire.Envelope") -> "wire.Envelope":
        return self._answer([self._send(envelope)])

    # The protocol message by message, for protocol tests and benches: the methods below are built on these.
    def send(self, envelope: "wire.Envelope") -> int:
        """Sends one Envelope under the next request id (set on it) and returns that id; answers are not awaited."""
        return self._send(envelope)

    def answer(self, *request_ids: int) -> "wire.Envelope":
        """The next message for one of `request_ids` (a FileChunk, an answer); an Error for one of them raises."""
        return self._answer(request_ids)

    def request(self, envelope: "wire.Envelope") -> "wire.Envelope":
        """send(), then answer() of it."""
        return self._call(envelope)

    @property
    def socket(self) -> socket.socket:
        """The connection's socket (TLS-wrapped with tls), e.g. to close it abruptly."""
        return self._sock

    @staticmethod
    def _envelope(body: str) -> Tuple["wire.Envelope", object]:
        envelope = wire.Envelope()
        message = getattr(envelope, body)
        message.SetInParent()
        return envelope, message

    # ---- §5.1 Status ----------------------------------------------------------------------------------

    def status(self) -> "wire.Status":
        envelope, _ = self._envelope("status_request")
        return self._call(envelope).status

    # ---- §5.2-5.3 Trials ------------------------------------------------------------------------------

    def start_trial(self, world: str = "eight_rooms", condition: str = "frontier", seed: int = 1, minutes: float = 0.0,
                    model: str = "", options: Optional[Dict[str, object]] = None, robot: str = "", domain: Optional[int] = None,
                    ros_namespace: str = "", rooms_yaml: str = "", memory: str = "") -> "wire.TrialStarted":
        """StartTrial (§5.2): `minutes` 0 is the server's default; `options` the trial settings by their dotted
        names ({"record": True, "curiosity.paper_gain": 0}; values are sent as text, booleans as true/false).
        Returns TrialStarted{trial_id, queue_position}."""
        envelope, start = self._envelope("start_trial")
        start.world, start.condition, start.seed, start.minutes = world, condition, seed, minutes
        start.model, start.robot, start.ros_namespace, start.rooms_yaml, start.memory = model, robot, ros_namespace, rooms_yaml, memory
        if domain is not None:
            start.domain = domain
        for name, value in (options or {}).items():
            start.options[name] = ("true" if value else "false") if isinstance(value, bool) else str(value)
        return self._call(envelope).trial_started

    def stop_trial(self, trial_id: str) -> str:
        """StopTrial (§5.3): the state the trial is in now ("cancelled" for a queued one, "running" for one that
        ends at its next tick)."""
        envelope, stop = self._envelope("stop_trial")
        stop.trial_id = trial_id
        return self._call(envelope).trial_stopping.state

    def list_trials(self, limit: int = 0) -> List["wire.TrialInfo"]:
        """ListTrials (§5.3): newest first; `limit` 0 is 100."""
        envelope, request = self._envelope("list_trials")
        request.limit = limit
        return list(self._call(envelope).trial_list.trials)

    def trial(self, trial_id: str) -> "wire.TrialInfo":
        """The TrialInfo of one trial among the newest 10000 (ListTrials); KeyError when it is not among them."""
        for info in self.list_trials(10000):
            if info.trial_id == trial_id:
                return info
        raise KeyError(f"trial_id: no trial '{trial_id}' among the newest 10000")

    # ---- §6 Streams -----------------------------------------------------------------------------------

    def subscribe(self, trial_id: str = "", streams: Iterable[str] = ("ssim", "pose", "events"), map_period_s: float = 0.0,
                  memory: str = "") -> int:
        """Subscribe (§6.1) to one trial ("" for every trial, those started later included) or, with "memory" among
        the streams, to a memory's versions. `streams` are names of STREAMS. Returns the subscription id."""
        envelope, request = self._envelope("subscribe")
        request.trial_id, request.map_period_s, request.memory = trial_id, map_period_s, memory
        for name in streams:
            if name not in STREAMS:
                raise ValueError(f"streams: '{name}' is none of {', '.join(STREAMS)}")
            request.streams.append(STREAMS[name])
        request_id = self._send(envelope)
        subscription = self._answer([request_id]).subscribed.subscription_id
        self._subscriptions[subscription] = request_id
        return subscription

    def unsubscribe(self, subscription_id: int) -> None:
        """Unsubscribe (§6.1); events of it still queued are dropped here."""
        envelope, request = self._envelope("unsubscribe")
        request.subscription_id = subscription_id
        self._call(envelope)
        request_id = self._subscriptions.pop(subscription_id, None)
        self._pending = collections.deque(e for e in self._pending if e.request_id != request_id)

    def events(self, subscription_id: Optional[int] = None) -> Iterator["wire.TrialEvent"]:
        """Every TrialEvent as it arrives, of one subscription or of all of this connection's. Endless: break out of
        it (or use watch()). Raises the Error the server sends before it closes the connection (ShuttingDown)."""
        wanted = None if subscription_id is None else self._subscriptions[subscription_id]
        while True:
            if self._pending:
                envelope = self._pending.popleft()
            else:
                envelope = self._receive()
                body = envelope.WhichOneof("body")
                if body == "error" and envelope.request_id == 0:
                    raise error_from(envelope.error)
                if body != "event":
                    continue
            if wanted is None or envelope.request_id == wanted:
                yield envelope.event

    def watch(self, trial_id: str, ssim: bool = True, pose: bool = False, events: bool = True, maps: bool = False,
              frames: bool = False, map_period_s: float = 0.0) -> Iterator["wire.TrialEvent"]:
        """The events of one trial, to its TrialEnd (the last one yielded), of the streams asked for:
        `for event in client.watch(trial_id, ssim=True, maps=True): ...`. A trial that has already ended yields
        nothing (nothing is replayed, §6.1). To follow a trial from its first tick, use start_and_watch()."""
        streams = self._watched_streams(ssim, pose, maps, frames)
        subscription = self.subscribe(trial_id, streams, map_period_s)
        try:
            if self.trial(trial_id).state in _ENDED:  # subscribed after its end: no End will come
                return
            yield from self._until_end(self.events(subscription), events)
        finally:
            self.unsubscribe(subscription)

    def start_and_watch(self, ssim: bool = True, pose: bool = False, events: bool = True, maps: bool = False, frames: bool = False,
                        map_period_s: float = 0.0, **start) -> Tuple["wire.TrialStarted", Iterator["wire.TrialEvent"]]:
        """start_trial(**start) with a subscription made before it (§6.1: so that not even a short trial's first
        events are missed): the TrialStarted, and the trial's events to its TrialEnd as watch() yields them."""
        streams = self._watched_streams(ssim, pose, maps, frames)
        subscription = self.subscribe("", streams, map_period_s)
        try:
            started = self.start_trial(**start)
        except BaseException:
            self.unsubscribe(subscription)
            raise

        def follow():
            try:
                mine = (e for e in self.events(subscription) if e.trial_id == started.trial_id)
                yield from self._until_end(mine, events)
            finally:
                self.unsubscribe(subscription)

        return started, follow()

    @staticmethod
    def _watched_streams(ssim: bool, pose: bool, maps: bool, frames: bool) -> List[str]:
        """The streams watch() subscribes to: those asked for, and EVENTS, which carries the TrialEnd."""
        return [name for name, on in (("ssim", ssim), ("pose", pose), ("maps", maps), ("frames", frames)) if on] + ["events"]

    @staticmethod
    def _until_end(stream: Iterator["wire.TrialEvent"], events: bool) -> Iterator["wire.TrialEvent"]:
        for event in stream:
            body = event.WhichOneof("body")
            if body == "end":
                yield event
                return
            if events or body not in _BODIES[wire.EVENTS]:
                yield event

    # ---- §7 Reports -----------------------------------------------------------------------------------

    def get_report(self, trial_id: str) -> "wire.ReportHeader":
        """GetReport without files: the header (its report_json holds the report when it fits in one chunk)."""
        envelope, request = self._envelope("get_report")
        request.trial_id = trial_id
        return self._call(envelope).report_header

    def download_report(self, trial_id: str, folder: PathLike, files: bool = True, recording: bool = False) -> ReportFiles:
        """GetReport with include_files (report.json, map.png, map.pgm, map.yaml) and, with `recording`, the trial's
        recording.mcap, written into `folder` (created), each checked against its size and SHA-256 first."""
        envelope, request = self._envelope("get_report")
        request.trial_id, request.include_files, request.include_recording = trial_id, files, recording
        request_id = self._send(envelope)
        header = self._answer([request_id]).report_header
        paths = self._receive_files(request_id, [(f.name, f.size, f.sha256) for f in header.files], pathlib.Path(folder))
        return ReportFiles(header, paths)

    def _receive_files(self, request_id: int, files: List[Tuple[str, int, str]], folder: pathlib.Path) -> Dict[str, pathlib.Path]:
        """The FileChunks of `files` (name, size, sha256), in order (§7), each into folder/name once it is whole."""
        folder.mkdir(parents=True, exist_ok=True)
        paths = {}
        for name, size, sha256 in files:
            if os.path.basename(name) != name or name in ("", ".", ".."):
                raise TransferError(f"{name!r}: not a plain file name")
            digest, received = hashlib.sha256(), 0
            with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{name}.", delete=False) as out:
                try:
                    while True:
                        chunk = self._answer([request_id]).file_chunk
                        if chunk.name != name or chunk.offset != received:
                            raise TransferError(f"{name}: a chunk of {chunk.name} at {chunk.offset}, expected {name} at {received}")
                        out.write(chunk.data)
                        digest.update(chunk.data)
                        received += len(chunk.data)
                        if chunk.last:
                            break
                    if received != size or digest.hexdigest() != sha256:
                        raise TransferError(f"{name}: {received} bytes of SHA-256 {digest.hexdigest()}, the header said {size} of {sha256}")
                except BaseException:
                    os.unlink(out.name)
                    raise
            paths[name] = folder / name
            os.replace(out.name, paths[name])
        return paths

    # ---- §5.4, §8 Models ------------------------------------------------------------------------------

    def list_models(self) -> List["wire.ModelInfo"]:
        envelope, _ = self._envelope("list_models")
        return list(self._call(envelope).model_list.models)

    def upload_model(self, weights: PathLike, manifest: Union[dict, str, PathLike, None] = None, tag: str = "",
                     progress: Optional[Callable[[int, int], None]] = None) -> "wire.ModelInfo":
        """UploadModel, then the weights as UploadChunks (§8): `weights` a checkpoint file, `manifest` a dict, its
        JSON text or a file of it (default: WEIGHTS.json beside the weights, as vemx-train writes it). `progress`
        is called with (bytes sent, total) after each chunk. Returns the stored model's ModelInfo."""
        weights = pathlib.Path(weights)
        if manifest is None:
            manifest = pathlib.Path(str(weights) + ".json")
        if isinstance(manifest, dict):
            manifest_json = json.dumps(manifest)
        elif isinstance(manifest, str) and manifest.lstrip().startswith("{"):
            manifest_json = manifest
        else:
            manifest_json = pathlib.Path(manifest).read_text(encoding="utf-8")
        size = weights.stat().st_size
        digest = hashlib.sha256()
        with open(weights, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
        envelope, request = self._envelope("upload_model")
        request.size, request.sha256, request.manifest_json, request.tag = size, digest.hexdigest(), manifest_json, tag
        ready = self._call(envelope).upload_ready
        chunk_bytes = min(ready.chunk_bytes or (1 << 20), self.welcome.max_frame_bytes - 64)
        chunk_ids, sent = [], 0
        with open(weights, "rb") as f:
            while True:
                data = f.read(chunk_bytes)
                last = sent + len(data) >= size
                envelope, chunk = self._envelope("upload_chunk")
                chunk.upload_id, chunk.offset, chunk.data, chunk.last = ready.upload_id, sent, data, last
                chunk_ids.append(self._send(envelope))
                sent += len(data)
                if progress:
                    progress(sent, size)
                if last:
                    break
        # Only the last chunk is answered; a refused one is answered with an Error under its own id (§8).
        return self._answer(chunk_ids).model_stored.model

    def download_model(self, model: str, path: PathLike) -> "wire.ModelInfo":
        """DownloadModel (§7): the weights of a tag or id into `path`, checked against the model's id (their SHA-256)."""
        envelope, request = self._envelope("download_model")
        request.model = model
        request_id = self._send(envelope)
        header = self._answer([request_id]).model_header
        path = pathlib.Path(path)
        name = f"{header.model.id}.pt"
        received = self._receive_files(request_id, [(name, header.size, header.model.id)], path.parent)
        os.replace(received[name], path)
        return header.model

    def tag_model(self, model: str, tag: str) -> "wire.ModelInfo":
        envelope, request = self._envelope("tag_model")
        request.model, request.tag = model, tag
        return self._call(envelope).model_tagged.model

    def swap_model(self, model: str, role: str = "", trial_id: str = "") -> "wire.ModelSwapped":
        """SwapModel (§5.4): with `trial_id`, the running trial's model at its next tick; else the `role`'s tag
        (the default of new trials)."""
        envelope, request = self._envelope("swap_model")
        request.model, request.role, request.trial_id = model, role, trial_id
        return self._call(envelope).model_swapped

    # ---- §5.7 Memories --------------------------------------------------------------------------------

    def create_memory(self, name: str, from_model: str) -> "wire.MemoryInfo":
        """CreateMemory: version 1 is the model `from_model` (a tag or id)."""
        envelope, request = self._envelope("create_memory")
        request.name = name
        setattr(request, "from", from_model)  # `from` is a Python keyword
        return self._call(envelope).memory_created.memory

    def list_memories(self) -> List["wire.MemoryInfo"]:
        envelope, _ = self._envelope("list_memories")
        return list(self._call(envelope).memory_list.memories)

    def memory_history(self, name: str) -> List["wire.MemoryVersion"]:
        """Its versions, oldest first."""
        envelope, request = self._envelope("get_memory_history")
        request.name = name
        return list(self._call(envelope).memory_history.versions)

    def snapshot_memory(self, name: str, tag: str) -> "wire.MemoryVersion":
        envelope, request = self._envelope("snapshot_memory")
        request.name, request.tag = name, tag
        return self._call(envelope).memory_snapshotted.version

    def reset_memory(self, name: str, to: str) -> "wire.MemoryVersion":
        """A new version from version `to` ("3" or "v3") or a model of the memory's lineage; returns it."""
        envelope, request = self._envelope("reset_memory")
        request.name, request.to = name, to
        return self._call(envelope).memory_reset.version

    def delete_memory(self, name: str) -> str:
        envelope, request = self._envelope("delete_memory")
        request.name = name
        return self._call(envelope).memory_deleted.name
