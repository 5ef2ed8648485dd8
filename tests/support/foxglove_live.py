"""The Foxglove app's side of a live graph run: clients that connect, subscribe, vanish, stall and crowd.

:func:`choreography` runs while ``scripts/run_graph.sh --foxglove PORT`` runs
(the tests' shared graph run, see ``tests/conftest.py``); what the clients
decoded is kept in :class:`LiveRun` for tests/test_foxglove_bridge.py to
compare with the bag of the same run.
"""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from support.foxglove_client import FoxgloveClient

STATE, GROUND_DIAG, BRIDGE_DIAG = "/uav1/state", "/ground/diagnostics", "/diagnostics"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def small_buffer_socket(port: int) -> socket.socket:
    """A connected TCP socket with a 4 KiB receive buffer (a slow client's, once it stops reading)."""
    raw = socket.socket()
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    raw.connect(("127.0.0.1", port))
    return raw


def listening_addresses(port: int) -> set[str]:
    """Local addresses of the LISTEN sockets on ``port`` (from /proc/net/tcp and tcp6)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:
                found.add(addr)
    return found


@dataclass
class LiveRun:
    """What the clients of one live run saw; ``error``: why the choreography stopped early, if it did."""

    out: Path
    port: int
    error: str | None = None
    listening: set[str] = field(default_factory=set)
    main: FoxgloveClient | None = None
    unsubscribed_ns: int = 0
    vanished_ns: int = 0
    vanished_frames: int = 0
    crowd: list[FoxgloveClient] = field(default_factory=list)
    crowd_window_s: float = 0.0
    slow_subscribed: int = 0


def choreography(run: LiveRun) -> None:
    """What the clients do during the run (about 25 s from the bridge's start)."""
    url = f"ws://127.0.0.1:{run.port}"
    run.listening = listening_addresses(run.port)
    main = run.main = FoxgloveClient(url).connect()
    assert main.wait_for_channels([STATE, GROUND_DIAG, BRIDGE_DIAG, "/uav2/state"], 60.0), sorted(main.channels)
    # A slow client: everything subscribed, a 4 KiB receive buffer, never read.
    slow = FoxgloveClient(url).connect(small_buffer_socket(run.port))
    slow.wait_for_channels(list(main.channels), 10.0)
    run.slow_subscribed = len(slow.subscribe(list(slow.channels)))
    # A client that subscribes to everything and vanishes mid-stream.
    gone = FoxgloveClient(url).connect()
    gone.wait_for_channels(list(main.channels), 10.0)
    gone.subscribe(list(gone.channels))
    gone.pump(1.0)
    run.vanished_frames = len(gone.frames)
    gone.vanish()
    run.vanished_ns = time.time_ns()
    ids = main.subscribe([STATE, GROUND_DIAG, BRIDGE_DIAG])
    main.pump(6.0)
    # Ten clients at once, each on two topics, read in threads of their own.
    run.crowd = [FoxgloveClient(url).connect() for _ in range(10)]
    for c in run.crowd:
        assert c.wait_for_channels([STATE, "/ground/uav1/state"], 10.0)
        c.subscribe([STATE, "/ground/uav1/state"])
    t0 = time.monotonic()
    threads = [threading.Thread(target=c.pump, args=(5.0,)) for c in [*run.crowd, main]]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    run.crowd_window_s = time.monotonic() - t0
    main.unsubscribe([ids[STATE]])
    run.unsubscribed_ns = time.time_ns()
    main.pump(4.0)
    closers = [threading.Thread(target=c.close) for c in [*run.crowd, main]]
    for t in closers:
        t.start()
    for t in closers:
        t.join()
    # The slow client stays connected until the graph stops: the bridge must stop all the same.
