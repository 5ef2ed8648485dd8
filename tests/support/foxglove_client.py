"""A Foxglove WebSocket protocol v1 client written from the spec, for the bridge's tests and benchmark.

It shares no code with the bridge (which uses the Foxglove SDK's server): the
JSON control messages (serverInfo, advertise, subscribe, unsubscribe) and the
binary Message Data frame (opcode 0x01, uint32 subscription id, uint64 log
time in ns, payload; little endian) are handled here, and payloads are
decoded with mcap_ros2's CDR decoder from the advertised ``ros2msg`` schema.

The client offers both names of the protocol, as the Foxglove app does:
``foxglove.websocket.v1`` and ``foxglove.sdk.v1`` (the Foxglove SDK's name for
the same protocol; its server accepts only that one).
"""

from __future__ import annotations

import json
import socket
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from websockets.sync.client import ClientConnection, connect

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
MESSAGE_DATA = 0x01
_HEADER = struct.Struct("<BIQ")


@dataclass
class Frame:
    """One Message Data frame: its subscription's topic, log time and CDR payload, when it arrived."""

    topic: str
    subscription: int
    log_time: int
    payload: bytes
    received_ns: int


@dataclass
class FoxgloveClient:
    url: str
    open_timeout: float = 10.0
    ws: ClientConnection | None = None
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)  # topic -> advertised channel
    subscriptions: dict[int, str] = field(default_factory=dict)  # subscription id -> topic
    frames: list[Frame] = field(default_factory=list)
    _next_id: int = 1
    _decoders: dict[str, Any] = field(default_factory=dict)

    def connect(self, sock: socket.socket | None = None) -> FoxgloveClient:
        """Open the connection (over ``sock`` if given, e.g. one with a small receive buffer)."""
        self.ws = connect(self.url, sock=sock, subprotocols=SUBPROTOCOLS, open_timeout=self.open_timeout,
                          close_timeout=2.0, ping_interval=None, max_size=None, compression=None, legacy=True)
        return self

    @property
    def subprotocol(self) -> str | None:
        assert self.ws is not None
        return self.ws.subprotocol

    def _handle(self, message: str | bytes) -> None:
        if isinstance(message, bytes):
            if message and message[0] == MESSAGE_DATA:
                _op, sub, log_time = _HEADER.unpack_from(message, 0)
                topic = self.subscriptions.get(sub)
                if topic is not None:  # frames queued before an unsubscribe are still counted, named
                    self.frames.append(Frame(topic, sub, log_time, bytes(message[_HEADER.size:]), time.time_ns()))
            return
        msg = json.loads(message)
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["topic"]] = channel
        elif op == "unadvertise":
            ids = set(msg["channelIds"])
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in ids}

    def pump(self, seconds: float) -> None:
        """Read whatever arrives for ``seconds``."""
        assert self.ws is not None
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            try:
                self._handle(self.ws.recv(timeout=left))
            except TimeoutError:
                return

    def wait_for_channels(self, topics: list[str], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not set(topics) <= set(self.channels) and time.monotonic() < end:
            self.pump(0.2)
        return set(topics) <= set(self.channels)

    def subscribe(self, topics: list[str]) -> dict[str, int]:
        assert self.ws is not None
        subs, ids = [], {}
        for topic in topics:
            sid = self._next_id
            self._next_id += 1
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
            self.subscriptions[sid] = topic
            ids[topic] = sid
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return ids

    def unsubscribe(self, ids: list[int]) -> None:
        assert self.ws is not None
        self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": ids}))

    def decode(self, frame: Frame) -> Any:
        """The frame's payload decoded with the advertised schema (mcap_ros2's CDR decoder)."""
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory

        decoder = self._decoders.get(frame.topic)
        if decoder is None:
            ch = self.channels[frame.topic]
            assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
            schema = Schema(id=ch["id"], name=ch["schemaName"], encoding="ros2msg", data=ch["schema"].encode())
            decoder = DecoderFactory().decoder_for("cdr", schema)
            self._decoders[frame.topic] = decoder
        return decoder(frame.payload)

    def close(self) -> None:
        if self.ws is not None:
            self.ws.close()

    def vanish(self) -> None:
        """Drop the TCP connection without a WebSocket close handshake, as a killed client's kernel does (RST)."""
        if self.ws is not None:
            sock = self.ws.socket
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.shutdown(socket.SHUT_RDWR)  # also wakes the connection's reader thread
            sock.close()


def layout_references(layout: Path) -> list[str]:
    """The message paths and topics a Foxglove layout file's panels name (strings starting with '/')."""

    def walk(node: Any) -> list[str]:
        out: list[str] = []
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("value", "topicToRender", "topicPath") and isinstance(value, str) and value.startswith("/"):
                    out.append(value)
                elif key == "topics" and isinstance(value, dict):
                    out.extend(value)
                else:
                    out.extend(walk(value))
        elif isinstance(node, list):
            for item in node:
                out.extend(walk(item))
        return out

    return walk(json.loads(layout.read_text())["configById"])


def layout_topics(layout: Path) -> set[str]:
    """The topics behind :func:`layout_references` (``/a/b{x==1}.c[0]`` -> ``/a/b``)."""
    return {ref.split(".", 1)[0].split("{", 1)[0] for ref in layout_references(layout)}
