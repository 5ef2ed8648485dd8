"""ROS 2 node ``lockstep_clock``: simulated time for a lockstep graph, one acknowledged phase at a time.

Usage::

    ros2 run netuav_sim lockstep_clock --ros-args -p n_uav:=2 -p control_period:=0.1 -p duration:=30.0

(``scripts/run_graph.sh --lockstep`` starts it last, after the nodes it
drives, all of them with ``lockstep:=true`` and ``use_sim_time:=true``.)

It waits until the relay, the ground station and a vehicle for every UAV
have said hello on ``/lockstep/ack``, every ``observers`` recorder records
all their topics (and ``settle`` s more), then for each
tick k of ``round(duration / control_period)``: publishes ``/clock`` =
``k T`` and runs the five phases (:mod:`netuav_sim.lockstep_barrier`),
publishing each phase's ``/lockstep/command`` when the previous one has
been acknowledged by every node that runs it. Simulated time therefore only
moves when the whole graph has finished the tick, whatever the machine's
speed: no deadline can be missed. At the end it publishes ``DONE`` and
``/clock`` = ``K T`` and exits 0; the launcher then stops the graph.

A phase not acknowledged within ``ack_timeout`` wall seconds ends the run:
one error line naming the node(s) it waits for, the tick and the phase, and
exit code 1 (a node that crashed, hangs or lost its connection); likewise a
participant that has not said hello within ``start_timeout``.

``stats`` (a file path) receives the run's timing as JSON: ticks, simulated
and wall seconds, ``rtf`` (simulated seconds per wall second) and the median
and maximum wall time per tick of the barrier itself (the tick's wall time
minus the longest work of each phase, as the participants report it), and
each phase's median longest work (where a tick's time goes).
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from netuav_common.errors import ConfigError
from netuav_common.lockstep import Phase, period_ns, tick_ns, tick_time
from netuav_common.param_specs import ParamSpec
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.lockstep import ACK_TOPIC, COMMAND_TOPIC, LOCKSTEP_QOS
from netuav_common.ros.qos import reliable_qos
from netuav_common.stamps import set_stamp
from netuav_msgs.msg import LockstepAck, LockstepCommand

from .lockstep_barrier import PHASES, Barrier, TickCost

__all__ = ["CLOCK_PARAMETERS", "ClockConfig", "LockstepClock", "clock_config_from_parameters", "main"]

NODE_NAME = "lockstep_clock"
_WATCH_PERIOD_S = 0.1

CLOCK_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("n_uav", 2, "fleet size N: UAVs 1..N each need a vehicle", 1, 1000),
    ParamSpec("control_period", 0.1, "T: one tick, s (the ground station's and the vehicles')", 1e-3, 10.0),
    ParamSpec("duration", 30.0, "simulated seconds to run: round(duration / T) ticks", 0.0),
    ParamSpec("ack_timeout", 5.0, "wall s a phase may wait for an acknowledgement; then the run ends with an "
              "error naming the node", 0.1),
    ParamSpec("start_timeout", 120.0, "wall s to wait for every participant's hello (an ns3 relay imports ns-3 "
              "first)", 1.0),
    ParamSpec("settle", 0.5, "wall s from the last hello to tick 0, for the last readers to match", 0.0),
    ParamSpec("stats", "", "write the run's timing to this JSON file at the end (empty: don't)"),
    ParamSpec("observers", [""], "full names of the recorders tick 0 waits for (netuav_bag.lockstep_observer); "
              "[''] for none"),
)


@dataclass(frozen=True)
class ClockConfig:
    n_uav: int
    control_period: float
    ticks: int
    ack_timeout_s: float
    start_timeout_s: float
    settle_s: float
    stats: str
    observers: tuple[str, ...] = ()


def clock_config_from_parameters(params: dict[str, Any]) -> ClockConfig:
    """The clock's configuration; ConfigError naming a bad value."""
    period = float(params["control_period"])
    period_ns(period)
    ticks = round(float(params["duration"]) / period)
    if ticks < 1:
        raise ConfigError(f"duration {params['duration']} s is less than one control period ({period} s)")
    return ClockConfig(int(params["n_uav"]), period, ticks, float(params["ack_timeout"]),
                       float(params["start_timeout"]), float(params["settle"]), str(params["stats"]),
                       tuple(str(name) for name in params["observers"] if name))


class LockstepClock:
    """Publishes ``/clock`` and the phases' commands, reads the acknowledgements, on ``node``."""

    def __init__(self, node: Node, config: ClockConfig) -> None:
        self.node = node
        self.config = config
        self.barrier = Barrier(config.n_uav, config.observers)
        self.cost = TickCost()
        self.finished: Future[int] = Future()
        self._log = node.get_logger()
        self._clock = node.create_publisher(Clock, "/clock", reliable_qos(10))
        self._commands = node.create_publisher(LockstepCommand, COMMAND_TOPIC, LOCKSTEP_QOS)
        node.create_subscription(LockstepAck, ACK_TOPIC, self._on_ack, LOCKSTEP_QOS)
        self._created = time.monotonic()
        self._ready_since: float | None = None
        self._phase_start = self._tick_start = self._run_start = 0.0
        self._wall_s = 0.0
        node.create_timer(_WATCH_PERIOD_S, self._watch)  # this node's clock is the wall clock: it makes sim time
        self._log.info(f"lockstep clock: {config.n_uav} UAVs, {config.ticks} ticks of {config.control_period:g} s; "
                       "waiting for the participants")

    # -- start and timeouts ------------------------------------------------------------
    def _watch(self) -> None:
        if self.finished.done():
            return
        now = time.monotonic()
        if self.barrier.phase_index >= 0:
            if now - self._phase_start > self.config.ack_timeout_s:
                b = self.barrier
                self._fail(f"tick {b.tick} (t={tick_time(b.tick, self.config.control_period):.2f} s), phase "
                           f"{b.phase.name}: no acknowledgement from {', '.join(b.waiting_for())} within "
                           f"{self.config.ack_timeout_s:g} s: it stopped answering")
            return
        missing = self.barrier.missing()
        if missing is None and self._commands.get_subscription_count() < len(self.barrier.participants):
            missing = "every participant's command reader to match"
        if missing is not None:
            self._ready_since = None
            if now - self._created > self.config.start_timeout_s:
                self._fail(f"no hello from {missing} within {self.config.start_timeout_s:g} s")
            return
        if self._ready_since is None:
            self._ready_since = now
            names = sorted(self.barrier.participants)
            self._log.info(f"lockstep: {len(names)} participants: {', '.join(names[:8])}"
                           + (f" and {len(names) - 8} more" if len(names) > 8 else ""))
        if now - self._ready_since >= self.config.settle_s:
            self._run_start = now
            self._command(0, 0, [])

    def _fail(self, why: str) -> None:
        self._log.error(f"lockstep: {why}")
        self.finished.set_result(1)

    # -- the ticks ---------------------------------------------------------------------
    def _on_ack(self, msg: LockstepAck) -> None:
        if self.finished.done():
            return
        if msg.phase == Phase.READY:
            if self.barrier.phase_index >= 0:
                return
            if msg.role == LockstepAck.ROLE_OBSERVER:
                self.barrier.observed(msg.node, list(msg.verified))
            else:
                self.barrier.hello(msg.node, msg.role, tuple(msg.uav_ids), msg.readers)
            return
        if self.barrier.ack(msg.node, msg.tick, msg.phase, list(msg.uav_ids), msg.work_s):
            self._next()

    def _next(self) -> None:
        b = self.barrier
        expect = b.expect()
        if b.phase_index + 1 < len(PHASES):
            self._command(b.tick, b.phase_index + 1, expect)
            return
        now = time.monotonic()
        self.cost.add(now - self._tick_start, b.tick_work_s)
        if b.tick + 1 < self.config.ticks:
            self._command(b.tick + 1, 0, [])
            return
        self._wall_s = now - self._run_start
        self._publish_clock(self.config.ticks)
        self._commands.publish(LockstepCommand(tick=self.config.ticks, phase=int(Phase.DONE)))
        self._log.info(f"lockstep: done: {self.summary()}")
        self._write_stats()
        self.finished.set_result(0)

    def _command(self, tick: int, phase_index: int, expect: list[int]) -> None:
        self.barrier.begin(tick, phase_index)
        now = time.monotonic()
        if phase_index == 0:
            self._tick_start = now
            self._publish_clock(tick)
        msg = LockstepCommand(tick=tick, time=tick_time(tick, self.config.control_period),
                              phase=int(PHASES[phase_index][0]), expect_uav_ids=expect)
        set_stamp(msg.stamp, tick_ns(tick, self.config.control_period))
        self._phase_start = now
        self._commands.publish(msg)

    def _publish_clock(self, tick: int) -> None:
        msg = Clock()
        set_stamp(msg.clock, tick_ns(tick, self.config.control_period))
        self._clock.publish(msg)

    # -- the record ----------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        """The run's timing (see the module's docstring)."""
        ticks = len(self.cost.tick_s)
        sim_s = ticks * self.config.control_period
        return {"n_uav": self.config.n_uav, "ticks": ticks, "sim_s": sim_s, "wall_s": self._wall_s,
                "rtf": sim_s / self._wall_s if self._wall_s > 0 else float("nan"),
                "tick_ms_median": statistics.median(self.cost.tick_s) * 1e3 if ticks else float("nan"),
                "barrier_ms_median": self.cost.median_barrier_ms(),
                "barrier_ms_max": max(self.cost.barrier_s) * 1e3 if ticks else float("nan"),
                "phase_work_ms_median": self.cost.phase_work_ms()}

    def summary(self) -> str:
        s = self.stats()
        return (f"{s['ticks']} ticks, {s['sim_s']:.1f} s simulated in {s['wall_s']:.1f} s wall (rtf {s['rtf']:.2f}), "
                f"barrier median {s['barrier_ms_median']:.2f} ms per tick")

    def _write_stats(self) -> None:
        if not self.config.stats:
            return
        try:
            Path(self.config.stats).write_text(json.dumps(self.stats(), indent=1) + "\n")
        except OSError as exc:
            self._log.error(f"could not write {self.config.stats}: {exc}")

    def stop(self) -> str:
        """Wait (1 s at most) until the last command reached every participant."""
        self._commands.wait_for_all_acked(Duration(seconds=1.0))
        return self.summary() if self.cost.tick_s else "no tick ran"


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``lockstep_clock``."""
    return run_node(NODE_NAME, list(sys.argv if args is None else args), clock_config_from_parameters,
                    LockstepClock, LockstepClock.stop, CLOCK_PARAMETERS,
                    finished=lambda clock: clock.finished)


if __name__ == "__main__":
    sys.exit(main())
