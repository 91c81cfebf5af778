"""A raw viser client (tests and benchmarks): viser's handshake, then every message it is sent, decoded.

`python -m app.viewer.wire_client PORT...` holds one client per port in its own process (as browsers
are) until its stdin closes; it prints "ready" once all are connected.
"""

from __future__ import annotations

import sys
import threading
from contextlib import ExitStack
from dataclasses import dataclass, field

import msgspec
import viser
import zstandard
from viser import _messages
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol


def decode(raw: bytes) -> bytes:
    """One websocket message -> its msgpack payload (zstd-decompressed) followed by its raw arrays.

    Wire format of viser.infra._infra._message_producer: 8 bytes decompressed size, 8 bytes
    compressed size (little endian), the zstd-compressed msgpack, then 8-byte-aligned raw buffers.
    """
    size = int.from_bytes(raw[:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], max_output_size=size)
    return inner + raw[16 + compressed :]


def message_types(raw: bytes) -> list[str]:
    size = int.from_bytes(raw[:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], max_output_size=size)
    return [m["type"] for m in msgspec.msgpack.decode(inner)["messages"]]


@dataclass
class RawClient:
    """Connects like the browser (subprotocol `viser-v{version}`), reports one camera, records all.

    viser registers a client (and runs its connect callbacks) only after its first camera message,
    so the client sends one; from then on it receives the broadcast and its own per-client stream.
    """

    port: int | None = None  # a scene's raw port (loopback) ...
    received: list[bytes] = field(default_factory=list)
    keep: bool = True  # False: take messages off the wire without keeping them (long runs)
    url: str | None = None  # ... or a WebSocket URL (the server's signed-in proxy of a scene)
    _ws: ClientConnection | None = None
    _thread: threading.Thread | None = None

    def __enter__(self) -> RawClient:
        assert (self.port is None) != (self.url is None), "a port or a URL"
        self._ws = connect(
            self.url or f"ws://127.0.0.1:{self.port}",
            subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
            max_size=None,
            compression=None,
        )
        camera = _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0),
            position=(3.0, 3.0, 3.0),
            fov=1.3,
            near=0.01,
            far=1000.0,
            image_height=480,
            image_width=640,
            look_at=(0.0, 0.0, 0.0),
            up_direction=(0.0, 0.0, 1.0),
        )
        self.send(camera)
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        assert self._ws is not None and self._thread is not None
        self._ws.close()
        self._thread.join(timeout=5)

    def send(self, message: _messages.Message) -> None:
        """Send a message as the browser does (plain msgpack of the message's dict)."""
        assert self._ws is not None
        self._ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _receive(self) -> None:
        assert self._ws is not None
        try:
            for raw in self._ws:
                assert isinstance(raw, bytes)
                if self.keep:
                    self.received.append(raw)
        except ConnectionClosed:
            pass

    def payload(self) -> bytes:
        """Everything received so far, decoded and concatenated."""
        return b"".join(decode(raw) for raw in list(self.received))

    def types(self) -> set[str]:
        return {t for raw in list(self.received) for t in message_types(raw)}


def hold(ports: list[int]) -> None:
    """Connect one client per port, say "ready", and keep them until stdin closes."""
    with ExitStack() as stack:
        for port in ports:
            stack.enter_context(RawClient(port, keep=False))
        print("ready", flush=True)
        while sys.stdin.read(1):
            pass


if __name__ == "__main__":
    hold([int(p) for p in sys.argv[1:]])
