"""ROS 2 vehicle node: one pybullet quadrotor with its uplink input buffer.

Usage::

    ros2 run netuav_vehicle vehicle --ros-args -r __ns:=/uav1 -p uav_id:=1 --params-file scenario.yaml

Topic names are relative to the node's namespace (``/uav<i>``, or
``/fleet_a/uav<i>`` in a namespaced fleet); ``uav_id`` only has to agree
with the namespace's last part (a warning otherwise).

Every control period (a ROS-clock timer at ``f_l = 1 / control_period``, so
it follows ``/clock`` under ``use_sim_time`` like the stamps), at ROS time
``t``, in the in-process simulator's order:

a. measure: publish ``state`` and ``ground_truth``
   (netuav_msgs/UavState, stamp ``t``), ``pose`` (geometry_msgs/PoseStamped),
   ``odom`` (nav_msgs/Odometry: frame ``world``, child ``<ns>/base_link``,
   twist in the child frame as nav_msgs specifies) and the same transform on
   ``/tf`` (tf2_msgs/TFMessage);
b. control tick: the buffer picks ``u(t)`` from the sequences received so far;
c. physics: ``physics_hz * control_period`` pybullet steps in one burst.

``control`` (netuav_msgs/ControlSequence) is validated on arrival
(:func:`~netuav_vehicle.sequence_check.check_sequence`); rejected messages are
dropped with a rate-limited warning (one per reason per 5 s) and counted per
reason (:data:`~netuav_vehicle.sequence_check.REJECT_REASONS`, including
``duplicate`` and ``reordered`` packets the buffer did not take).

Counters: every ``DIAGNOSTICS_PERIOD_S`` (1 s) the node
publishes a diagnostic_msgs/DiagnosticArray on ``/diagnostics`` with
one DiagnosticStatus ``<node's full name>`` (hardware_id ``uav<i>``): level OK, or WARN while in failsafe
or when messages were rejected in the last period; values ``ticks``,
``sequences_accepted``, ``failsafe``, ``failsafe_ticks``,
``rejected_total``, ``rejected.<reason>`` for every reason, and
``errors.<where>``. Entering and leaving failsafe is logged once each time.

In lockstep (``lockstep:=true``, with ``use_sim_time``) there is no timer:
the lockstep clock orders a. (phase ``STATES``) and b.-c. (phase ``APPLY``,
once the sequences the relay released in the tick have arrived; they are
taken in that order), at the tick's time ``k * control_period``
(:mod:`netuav_vehicle.vehicle_lockstep`), and the wind is seeded as the
in-process simulator's episode 0 (``[episode_seed(seed), uav_id]``).

Parameters: :data:`~netuav_vehicle.parameters.VEHICLE_PARAMETERS`
(``planning_gain`` changes live) and ``lockstep``.

An invalid configuration prints one line ``vehicle: invalid configuration:
...`` and exits with code 2 before any topic is created.
"""

from __future__ import annotations

import math
import sys
from collections import Counter, deque
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from tf2_msgs.msg import TFMessage

from netuav_common.lockstep import episode_seed, tick_seconds
from netuav_common.reject_log import RejectLog
from netuav_common.ros.clock import watch_clock_jumps
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.lockstep import lockstep_enabled
from netuav_common.ros.qos import DATA_QOS, reliable_qos
from netuav_common.stamps import stamp_ns, stamp_seconds
from netuav_common.topics import DIAGNOSTICS_TOPIC, TF_TOPIC
from netuav_msgs.msg import ControlSequence, UavState

from . import vehicle_messages as vm
from .parameters import VEHICLE_PARAMETERS, VehicleConfig, vehicle_config_from_parameters
from .quadrotor import QuadrotorWorld
from .sequence_check import REJECT_REASONS, Offer, check_sequence
from .vehicle_core import Measurement, VehicleCore
from .vehicle_lockstep import VehicleLockstep
from .wind import WindModel

__all__ = ["VehicleNode", "main"]

NODE_NAME = "vehicle"
WARN_THROTTLE_S = 5.0
DIAGNOSTICS_PERIOD_S = 1.0

# tf2_ros's dynamic broadcaster QoS: reliable, volatile, keep last 100.
TF_QOS = reliable_qos(100)

# Deeper reader queue for the uplink: a burst (or a stalled executor) must not
# overwrite sequences before validation has seen and counted them.
INPUT_QOS = reliable_qos(50)


class VehicleNode:
    """Topics, timer, pybullet world and :class:`VehicleCore` of one UAV, on ``node``."""

    def __init__(self, node: Node, config: VehicleConfig,
                 tf_out: Callable[[TFMessage], None] | None = None) -> None:
        self.node = node
        self.config = config
        self._clock = node.get_clock()
        self._log = node.get_logger()
        i = config.uav_id
        self.lockstep = lockstep_enabled(node)
        self.world = QuadrotorWorld(physics_hz=config.physics_hz)
        quad = self.world.add_vehicle(config.params, config.initial_position)
        wind_seed = episode_seed(config.seed) if self.lockstep else config.seed
        wind = WindModel(config.wind, [wind_seed, i]) if config.wind.enabled else None
        self.core = VehicleCore(i, quad, config.control_period, config.planning_gain, config.altitude,
                                config.expected_length, config.tracking, wind)
        self.substeps = max(1, int(round(config.physics_hz * config.control_period)))
        self.rejects = RejectLog(node.get_logger().warning, WARN_THROTTLE_S)
        self.rejected = self.rejects.counts
        self.stale = 0  # accepted by validation, discarded by the buffer (not newer)
        self.errors: Counter[str] = Counter()
        self._uplink_delay = 0.0
        self.failsafe_ticks = 0
        self._in_failsafe: bool | None = None
        self._rejected_at_last_diag = 0
        self._diag_pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        self.state_pub = node.create_publisher(UavState, "state", DATA_QOS)
        self._truth_pub = node.create_publisher(UavState, "ground_truth", DATA_QOS)
        self._pose_pub = node.create_publisher(PoseStamped, "pose", DATA_QOS)
        self._odom_pub = node.create_publisher(Odometry, "odom", DATA_QOS)
        # ``tf_out``: where the transform goes instead of this node's own /tf publisher (the fleet's batch).
        self._tf_out = tf_out or node.create_publisher(TFMessage, TF_TOPIC, TF_QOS).publish
        self.base_frame = vm.base_link_frame(node.get_namespace())
        # Lockstep: sequences wait here until the clock's APPLY takes them (on_arrival: tell the participant).
        self.arrived: deque[ControlSequence] = deque()
        self.on_arrival: Callable[[], None] = lambda: None
        self.control_sub = node.create_subscription(ControlSequence, "control", self.on_sequence, INPUT_QOS)
        if node.get_namespace().rsplit("/", 1)[-1] != f"uav{i}":
            self._log.warning(f"namespace {node.get_namespace()} does not end in uav{i} (uav_id {i})")
        self._timer = None if self.lockstep else node.create_timer(config.control_period, self.tick)
        self._diag_timer = node.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics)
        self._log.info(f"{node.get_fully_qualified_name()} (uav{i}): start {config.initial_position}, "
                       f"f_l {1.0 / config.control_period:g} Hz, "
                       f"{self.substeps} physics steps per tick")
        self._clock_jumps = watch_clock_jumps(node, self.on_clock_jump)

    def on_clock_jump(self, delta_s: float) -> str:
        """ROS time jumped (e.g. a looping player): the core drops a plan stamped on the old timeline."""
        return self.core.on_clock_jump(delta_s)

    # ------------------------------------------------------------ control tick
    def tick(self) -> None:
        """The real-time control tick, at ROS time: measure, apply, step."""
        now_ns = self._clock.now().nanoseconds
        t = now_ns * 1e-9
        self.measure(now_ns, t)
        self.apply_and_step(t)

    def measure(self, now_ns: int, t: float) -> None:
        """a.: measure at ``t`` and publish, stamped ``now_ns``."""
        try:
            m = self.core.measure(t)
            self._publish_measurement(now_ns, m)
        except ValueError as exc:
            self._count_error("measure", exc)

    def apply_and_step(self, t: float) -> None:
        """b. and c.: the buffer's input for ``t``, then the physics of one period."""
        try:
            report = self.core.control_tick(t)
            d = report.uplink_delay_s
            self._uplink_delay = float(d) if math.isfinite(d) else 0.0
            self._note_failsafe(report.failsafe, report.reason, t)
        except ValueError as exc:
            self._count_error("control_tick", exc)
        try:
            self.world.step(self.substeps)
        except ValueError as exc:
            self._count_error("physics", exc)

    def _note_failsafe(self, failsafe: bool, reason: str, t: float) -> None:
        if failsafe:
            self.failsafe_ticks += 1
        if failsafe == self._in_failsafe:
            return
        previous, self._in_failsafe = self._in_failsafe, failsafe
        if failsafe and previous is not None:
            self._log.warning(f"uav{self.config.uav_id}: failsafe (hold position) at t={t:.2f} s: {reason}")
        elif not failsafe:
            self._log.info(f"uav{self.config.uav_id}: following the plan at t={t:.2f} s "
                           f"({self.failsafe_ticks} failsafe ticks so far)")

    def _count_error(self, where: str, exc: Exception) -> None:
        self.errors[where] += 1
        self._log.error(f"{where} failed ({self.errors[where]} so far): {exc}",
                        throttle_duration_sec=WARN_THROTTLE_S)

    def _publish_measurement(self, now_ns: int, m: Measurement) -> None:
        state, pose, odom, tf = vm.measurement_messages(now_ns, m, self._uplink_delay, self.base_frame)
        self.state_pub.publish(state)
        self._truth_pub.publish(state)
        self._pose_pub.publish(pose)
        self._odom_pub.publish(odom)
        self._tf_out(tf)

    # ------------------------------------------------------------ uplink
    def on_sequence(self, msg: ControlSequence) -> None:
        if self.lockstep:
            self.arrived.append(msg)
            self.on_arrival()
            return
        self.take_sequence(msg, self._clock.now().nanoseconds * 1e-9, stamp_seconds(msg.header.stamp))

    def take_arrived(self, count: int, now_s: float) -> None:
        """Lockstep: offer the first ``count`` sequences that arrived, in order, at the tick's time ``now_s``."""
        for _ in range(count):
            msg = self.arrived.popleft()
            try:
                stamp_s = tick_seconds(stamp_ns(msg.header.stamp), self.config.control_period)
            except ValueError as exc:
                self.rejects.reject("invalid", now_s, partial(str, f"rejected ControlSequence seq {msg.seq}: {exc}"))
                continue
            self.take_sequence(msg, now_s, stamp_s)

    def take_sequence(self, msg: ControlSequence, now_s: float, stamp_s: float) -> None:
        """Validate a received sequence at ``now_s`` and offer it to the buffer; count a refusal."""
        try:
            problem = check_sequence(
                uav_id=msg.uav_id, control_period=msg.control_period, inputs_x=msg.inputs_x,
                inputs_y=msg.inputs_y, stamp_s=stamp_s, now_s=now_s, own_uav_id=self.config.uav_id,
                own_period=self.config.control_period, expected_length=self.config.expected_length,
                reference_x=msg.reference_x, reference_y=msg.reference_y)
            if problem is None:
                inputs = np.column_stack([np.asarray(msg.inputs_x, dtype=float),
                                          np.asarray(msg.inputs_y, dtype=float)])
                outcome = self.core.offer_sequence(stamp_s, inputs, int(msg.seq))
                if outcome is Offer.ACCEPTED:
                    return
                self.stale += 1
                problem = (outcome.value, f"stamp {stamp_s:.3f} is not newer than the held sequence's "
                           f"{self.core.buffer.latest_stamp:.3f}")
        except (ValueError, TypeError, OverflowError) as exc:
            problem = ("invalid", str(exc))
        reason, text = problem
        self.rejects.reject(reason, now_s, lambda: f"rejected ControlSequence seq {msg.seq} ({reason}): {text} "
                                                   f"(rejected so far: {dict(self.rejected)})")

    # ------------------------------------------------------------ diagnostics
    def counters(self) -> dict[str, int]:
        """The node's counters, as published on ``/diagnostics``."""
        values = {"ticks": self.core.tick_count, "sequences_accepted": self.core.buffer.accepted_count,
                  "failsafe": int(bool(self._in_failsafe)), "failsafe_ticks": self.failsafe_ticks,
                  "rejected_total": sum(self.rejected.values())}
        values.update({f"rejected.{r}": self.rejected.get(r, 0) for r in REJECT_REASONS})
        values.update({f"errors.{w}": self.errors.get(w, 0) for w in ("measure", "control_tick", "physics")})
        return values

    def publish_diagnostics(self) -> None:
        values = self.counters()
        new_rejects = values["rejected_total"] - self._rejected_at_last_diag
        self._rejected_at_last_diag = values["rejected_total"]
        self._diag_pub.publish(vm.diagnostics(self._clock.now().nanoseconds, self.node.get_fully_qualified_name(),
                                              self.config.uav_id, values, new_rejects))

    def retune(self, config: VehicleConfig, _changed: set[str]) -> None:
        """Apply a validated live parameter change."""
        self.core.retune(config.planning_gain)
        self.config = config

    # ------------------------------------------------------------ shutdown
    def close(self) -> None:
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
        self.node.destroy_timer(self._diag_timer)
        self.world.close()

    def summary(self) -> str:
        b = self.core.buffer
        return (f"{self.core.tick_count} ticks, {b.accepted_count} sequences accepted, {self.stale} not newer, "
                f"{self.failsafe_ticks} failsafe ticks, rejected {dict(self.rejected) or 0}, "
                f"errors {dict(self.errors) or 0}")


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``vehicle``."""

    def stop(vehicle: VehicleNode) -> str:
        summary = vehicle.summary()
        vehicle.close()
        return summary

    participants: list[VehicleLockstep] = []  # kept for the node's life

    def start(node: Node, config: VehicleConfig) -> VehicleNode:
        vehicle = VehicleNode(node, config)
        if vehicle.lockstep:
            participants.append(VehicleLockstep(node, [vehicle]))
        return vehicle

    return run_node(NODE_NAME, list(sys.argv if args is None else args), vehicle_config_from_parameters, start, stop,
                    VEHICLE_PARAMETERS, live=VehicleNode.retune, lockstep=True)


if __name__ == "__main__":
    sys.exit(main())
