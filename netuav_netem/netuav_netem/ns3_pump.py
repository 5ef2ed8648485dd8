"""ns-3 links behind a real-time clock: the relay's side of the co-simulation.

:class:`Ns3Pump` owns an :class:`~netuav_netem.ns3_links.Ns3Links` and drives
it from one thread: every ``step_s`` it moves the UAVs to their latest
reported positions, injects the packets that arrived since the last step (at
their arrival times), and advances ns-3 to the clock's present. A delivery
ns-3 produces is handed on with its release time on the clock. ns-3 runs
behind real time by up to one step plus its own computing time; a delivery
handed on more than ``late_after_s`` after its release time is *late*: it is
still delivered (as soon as possible), and counted, so a configuration ns-3
cannot keep up with shows in the counts instead of silently skewing delays.

ns-3 must be used from the thread that created its simulator, so the pump
opens the links in its own thread (:meth:`Ns3Pump.start` waits for that).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .ns3_links import Ns3Links

__all__ = ["LATE_AFTER_S", "STEP_S", "Ns3Pump", "PumpStats"]

#: Period of the pump thread, s.
STEP_S = 0.001
#: A delivery handed on later than this after its release time counts as late, s.
LATE_AFTER_S = 0.005

#: Called with (release time on the clock in ns, delay in s, late) for a delivered packet.
OnDelivered = Callable[[int, float, bool], None]


@dataclass
class PumpStats:
    """Counts since start; ``max_lag_s`` is the largest lateness of a handed-on delivery."""

    sent: int = 0
    delivered: int = 0
    late: int = 0
    lost: int = 0
    max_lag_s: float = 0.0

    @property
    def late_fraction(self) -> float:
        return self.late / self.delivered if self.delivered else 0.0


@dataclass
class _Inbound:
    uav_id: int
    direction: str
    sent_ns: int
    size: int
    on_delivered: OnDelivered
    on_lost: Callable[[], None] | None


@dataclass
class Ns3Pump:
    """Runs the links ``open_links`` returns on the clock ``now_ns`` (ns), with link time 0 at ``t0_ns``."""

    open_links: Callable[[], Ns3Links]
    now_ns: Callable[[], int]
    t0_ns: int
    step_s: float = STEP_S
    late_after_s: float = LATE_AFTER_S
    stats: PumpStats = field(default_factory=PumpStats)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _inbox: list[_Inbound] = field(default_factory=list, repr=False)
    _positions: dict[int, tuple[float, float, float]] = field(default_factory=dict, repr=False)
    _stop: threading.Event = field(default_factory=threading.Event, repr=False)
    _thread: threading.Thread | None = field(default=None, repr=False)
    links: Any = field(default=None, init=False)
    _error: BaseException | None = field(default=None, init=False, repr=False)

    def submit(self, uav_id: int, direction: str, sent_ns: int, size: int, on_delivered: OnDelivered,
               on_lost: Callable[[], None] | None = None) -> None:
        """A packet of ``size`` bytes arrived at ``sent_ns`` on (UAV, direction); thread-safe."""
        with self._lock:
            self._inbox.append(_Inbound(uav_id, direction, sent_ns, size, on_delivered, on_lost))

    def move(self, uav_id: int, xyz: Any) -> None:
        """UAV ``uav_id`` was reported at ``xyz`` (m); applied at the next step. Thread-safe."""
        x, y, z = (float(v) for v in xyz)
        with self._lock:
            self._positions[uav_id] = (x, y, z)

    def step(self) -> None:
        """One step: positions, new packets, ns-3 up to now. Called by the thread (or a test)."""
        with self._lock:
            inbox, self._inbox = self._inbox, []
            positions, self._positions = self._positions, {}
        links, t0 = self.links, self.t0_ns
        for uav_id, xyz in positions.items():
            links.move(uav_id, xyz)
        for p in inbox:
            links.send((p.sent_ns - t0) * 1e-9, p.uav_id, p.direction, p.size, self._deliver(p), p.on_lost)
        self.stats.sent += len(inbox)
        before = sum(links.lost.values())
        links.advance(max((self.now_ns() - t0) * 1e-9, links.channel.now_s))
        self.stats.lost += sum(links.lost.values()) - before

    def _deliver(self, p: _Inbound) -> Callable[[float, float], None]:
        def on(release_s: float, delay_s: float) -> None:
            release_ns = p.sent_ns + round(delay_s * 1e9)
            lag = (self.now_ns() - release_ns) * 1e-9
            late = lag > self.late_after_s
            self.stats.delivered += 1
            self.stats.late += late
            self.stats.max_lag_s = max(self.stats.max_lag_s, lag)
            p.on_delivered(release_ns, delay_s, late)
        return on

    def _run(self, ready: threading.Event) -> None:
        try:
            self.links = self.open_links()
        except BaseException as exc:  # noqa: BLE001 - handed to start()
            self._error = exc
            return
        finally:
            ready.set()
        try:
            while not self._stop.wait(self.step_s):
                self.step()
        finally:
            self.links.close()

    def start(self, timeout_s: float = 120.0) -> None:
        """Open the links in the pump thread (imports ns-3 the first time) and start stepping."""
        ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(ready,), name="ns3_pump", daemon=True)
        self._thread.start()
        if not ready.wait(timeout_s):
            raise RuntimeError(f"the ns-3 channel did not open within {timeout_s} s")
        if self._error is not None:
            raise self._error

    def stop(self) -> None:
        """Stop the thread; it closes the ns-3 channel (packets in flight are discarded)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
