"""ROS 2 node ``ground_station``: a thin rclpy adapter around GroundStationCore.

Topic names are relative to the node's namespace (the fleet's: ``/`` or
e.g. ``/fleet_a``). Subscribes to every UAV's delayed state
(``ground/uav<i>/state``; in the ``oracle`` mode also to its undelayed
``uav<i>/ground_truth``, the bound no compensation can beat), feeds the core
the field ``planner_state`` names (``reference``: the UAV's trajectory
reference x*; ``position``: its measured position), runs the joint MPC at f_l
on the ROS clock from the first tick (from ``initial_positions`` until a UAV
is observed; the oracle waits for its ground truth), and publishes one
ControlSequence per UAV (``ground/uav<i>/control``), GroundDiagnostics
(``ground/diagnostics``) and, in frame ``world``, each UAV's estimated path
(``ground/uav<i>/estimated_path``, once per ``PATH_EVERY`` steps with the last
``PATH_LENGTH`` of those poses: 1 Hz, one minute) and the reference
(``ground/reference_path``, latched, 1 Hz) as nav_msgs/Path, and both as
visualization_msgs/MarkerArray (``ground/markers``, 1 Hz: a sphere per UAV at
its estimate and at its current reference point, z = 0).
Parameters: :data:`netuav_ground.parameters.GROUND_PARAMETERS`, declared with
descriptors; the MPC weights and bounds, ``stale_timeout``, ``compensation``
and its ``estimator.*`` parameters change live (validated; an invalid value
is refused with its reason). A live change of method keeps the observations
and pending training pairs; a method used before returns with what it
learned (:meth:`~netuav_ground.ground_core.GroundStationCore.retune`).

Learning: in ``online`` mode (with ``estimator.train_every_step``, the
default) every training pair matched since the last step is learned right
after that step's plans are published, so learning never delays a plan;
``GroundDiagnostics.learner_last_update`` is the time of the latest update,
and ``learner.checkpoint`` is written every ``learner.episode_length``.
Batch (and per-episode online) learning runs once per
``learner.episode_length`` in a worker thread
(:class:`~netuav_ground.episode_training.EpisodeTrainer`), and the
checkpoint is written when it is installed.

Input validation: every received UavState is checked with
:func:`~netuav_ground.observations.check_observation` (uav_id of the topic,
every numeric field finite, |position| <= 1 km, stamp at most 1 s ahead and
60 s behind the node's clock) and then by the core (duplicates, reordering).
A dropped message gives a rate-limited warning (one per reason per 5 s) and
counts in ``GroundDiagnostics.rejected_messages``; the per-reason counts are
logged every ``REJECT_LOG_PERIOD_S`` while they change, and at shutdown.
Reordered observations are counted (``reordered`` in that log line) but not
as rejected: they still train the learner.

The compensation method is found by name (``compensation``: a shipped one
or an installed plugin, :mod:`netuav_ground.estimators`), its own
``estimator.*`` parameters declared from the parameter file like the others
and validated by it; estimates it fails to give are replaced by linear
compensation and counted in ``GroundDiagnostics.estimator_fallbacks``.

Lockstep (``lockstep:=true``, with ``use_sim_time``): no timer; the lockstep
clock's phase ``PLANS`` of tick k runs the step at ``t_k = k T`` once the
observations the relay released in the tick (and, for the oracle, every
UAV's ground truth of the tick) have arrived, taking them in the relay's
order (:mod:`netuav_ground.ground_lockstep`); an episode update (batch learning) is
waited for in the step that starts it.

An invalid configuration (or an unreadable ``learner.checkpoint``) prints one
line ``ground_station: invalid configuration: ...`` and exits with code 2
before any topic is created.
"""

from __future__ import annotations

import sys
from collections import deque
from functools import partial
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from netuav_common.errors import config_errors
from netuav_common.lockstep import tick_seconds
from netuav_common.reject_log import RejectLog
from netuav_common.ros.clock import watch_clock_jumps
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.lockstep import lockstep_enabled
from netuav_common.ros.qos import DATA_QOS, reliable_qos
from netuav_common.stamps import seconds_to_ns, set_stamp, stamp_ns, stamp_seconds
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_msgs.msg import ControlSequence, GroundDiagnostics, UavState

from . import ground_messages as gm
from .checkpoint import restore_checkpoint
from .episode_training import EpisodeTrainer
from .ground_config import GroundConfig
from .ground_core import GroundStationCore, GroundStep
from .ground_lockstep import GroundLockstep
from .observations import MAX_AGE_S, MAX_FUTURE_S, ObservationOutcome, check_observation
from .parameters import (
    GROUND_PARAMETERS,
    GroundNodeSettings,
    ground_config_from_parameters,
    ground_extra_parameter,
)

NODE_NAME = "ground_station"
# Deeper reader queue for the downlink: a burst must not overwrite states
# before validation has seen and counted them.
INPUT_QOS = reliable_qos(50)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
PATH_EVERY = 10  # steps between path poses and path messages: 1 Hz at f_l = 10 Hz
PATH_LENGTH = 60  # poses kept per estimated path: the last minute at one pose per second
WARN_THROTTLE_S = 5.0  # at most one warning per reject reason per this many seconds
REJECT_LOG_PERIOD_S = 10.0  # per-reason counts logged this often while they change
DIAGNOSTICS_PERIOD_S = 1.0  # /diagnostics period, s
#: Counted, but not as rejected: reordered states still train the learner; malformed ones the core counts.
#: The per-reason counts are keyed by the outcomes' plain string values, the names the logs show.
NOT_REJECTED = (ObservationOutcome.REORDERED.value, ObservationOutcome.MALFORMED.value)

__all__ = ["GroundStation", "main"]


class GroundStation:
    """Topics, timers and :class:`GroundStationCore` of the ground station, on ``node``."""

    def __init__(self, node: Node, configs: tuple[GroundConfig, GroundNodeSettings]) -> None:
        self.node = node
        self.config, self.settings = configs
        self.lockstep = lockstep_enabled(node)
        with config_errors():  # the core builds every UAV's estimator: a refused method setting is the user's
            self.core = GroundStationCore(self.config)
        self._log = node.get_logger()
        if self.settings.checkpoint and restore_checkpoint(self.settings.checkpoint, self.core.estimators):
            self._log.info(f"restored the learner from {self.settings.checkpoint} "
                           f"({self.core.learner_samples} samples)")
        self.trainer = EpisodeTrainer(self.core, self.settings.episode_length_s, self._now(),
                                      self.settings.checkpoint, self._log.error, wait=self.lockstep)
        self.rejects = RejectLog(self._log.warning, WARN_THROTTLE_S)
        n = self.config.n_uav
        self.control_pubs = [node.create_publisher(ControlSequence, f"ground/uav{q + 1}/control", DATA_QOS)
                              for q in range(n)]
        self._path_pubs = [node.create_publisher(PathMsg, f"ground/uav{q + 1}/estimated_path", DATA_QOS)
                           for q in range(n)]
        self._paths: list[deque[PoseStamped]] = [deque(maxlen=PATH_LENGTH) for _ in range(n)]
        self._diag_pub = node.create_publisher(GroundDiagnostics, "ground/diagnostics", DATA_QOS)
        self._ref_pub = node.create_publisher(PathMsg, "ground/reference_path", LATCHED_QOS)
        self._marker_pub = node.create_publisher(MarkerArray, "ground/markers", DATA_QOS)
        self._ros_diag_pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        self.state_subs = [node.create_subscription(UavState, f"ground/uav{q + 1}/state",
                                                    partial(self._on_state, q), INPUT_QOS) for q in range(n)]
        self.truth_subs: list[Any] = []
        # Lockstep: what arrived, until the clock's PLANS takes it (on_arrival: tell the participant).
        self.arrived: list[deque[UavState]] = [deque() for _ in range(n)]
        self.truth_arrived: list[dict[int, np.ndarray]] = [{} for _ in range(n)]  # stamp ns -> planner state
        self.on_arrival: Any = lambda: None
        self._truth = np.full((n, 2), np.nan)  # the oracle's newest ground truth per UAV
        self._truth_subscribed = False
        self._subscribe_truth_if_needed()
        self._seq = [0] * n
        self._last_step: GroundStep | None = None
        self._learner_update_s = 0.0
        self._logged_counts: dict[str, int] = {}
        if not self.lockstep:
            node.create_timer(self.config.control_period, self._on_tick)
        node.create_timer(REJECT_LOG_PERIOD_S, self._log_reject_counts)
        node.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_ros_diagnostics)
        self._log.info(f"ground station: {n} UAVs, compensation {self.config.compensation}, "
                       f"Np={self.config.mpc.horizon} Nu={self.config.mpc.control_horizon}, "
                       f"f_l={1 / self.config.control_period:g} Hz")
        self._clock_jumps = watch_clock_jumps(node, self.on_clock_jump)

    def on_clock_jump(self, delta_s: float) -> str:
        """ROS time jumped (e.g. a looping player): reset the core; the episode clock goes on from the new time."""
        self.trainer.shift(delta_s)
        return self.core.on_clock_jump(delta_s)

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _stamp(self, t: float) -> Any:
        return set_stamp(Time(), seconds_to_ns(t))

    def retune(self, configs: tuple[GroundConfig, GroundNodeSettings], _changed: set[str]) -> None:
        """Apply a validated live change (MPC weights and bounds, stale_timeout, the method)."""
        with config_errors():  # refused: nothing changed (the parameter service reports the reason)
            self.core.retune(configs[0])
        self.config = configs[0]
        self._subscribe_truth_if_needed()

    def _subscribe_truth_if_needed(self) -> None:
        """The oracle reads each UAV's undelayed ``uav<i>/ground_truth``; subscribed once it is chosen."""
        if self.core.needs_truth and not self._truth_subscribed:
            self._truth_subscribed = True
            self.truth_subs = [self.node.create_subscription(UavState, f"uav{q + 1}/ground_truth",
                                                             partial(self._on_truth, q), INPUT_QOS)
                               for q in range(self.config.n_uav)]

    # -- inputs ---------------------------------------------------------------------
    def _reject(self, reason: str, detail: str) -> None:
        self.rejects.reject(reason, self._now(), lambda: f"dropped a state message ({reason}): {detail} "
                                                         f"({self.rejects.counts[reason]} {reason} so far)")

    def _planner_state(self, msg: UavState) -> np.ndarray:
        """The x-y of the state the planner feeds back (``planner_state``): the reference x* or the position."""
        point = msg.reference if self.config.planner_state == "reference" else msg.position
        return np.array((point.x, point.y), dtype=float)

    def _on_state(self, q: int, msg: UavState) -> None:
        if self.lockstep:
            self.arrived[q].append(msg)
            self.on_arrival()
            return
        self.take_state(q, msg, self._now())

    def take_state(self, q: int, msg: UavState, now_s: float) -> None:
        """Validate a received state at ``now_s`` and offer it to the core; count a refusal."""
        try:
            # A lockstep stamp is a tick: put it back on the grid exactly as the simulator has it.
            stamp = (tick_seconds(stamp_ns(msg.header.stamp), self.config.control_period) if self.lockstep
                     else stamp_seconds(msg.header.stamp))
            p, r, a, v = msg.position, msg.reference, msg.attitude, msg.velocity
            problem = check_observation(
                uav_id=msg.uav_id, expected_uav_id=q + 1, stamp_s=stamp, now_s=now_s,
                position=(p.x, p.y, p.z), other_fields=(r.x, r.y, r.z, a.x, a.y, a.z, v.x, v.y, v.z,
                                                         *msg.applied_input, msg.uplink_delay),
                max_future_s=MAX_FUTURE_S, max_age_s=MAX_AGE_S)
            if problem is not None:
                return self._reject(*problem)
            outcome = self.core.offer_observation(q, stamp, self._planner_state(msg),
                                                  np.array((v.x, v.y, *msg.applied_input)))
            if outcome is ObservationOutcome.DUPLICATE:
                self._reject(outcome.value, f"UAV {q + 1}: stamp {stamp:.3f} (seq {msg.seq}) was received already")
            elif outcome is ObservationOutcome.REORDERED:
                self.rejects.counts[outcome.value] += 1
            elif outcome is ObservationOutcome.MALFORMED:
                self._reject(outcome.value, f"UAV {q + 1}: the core refused the observation")
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the station
            self._reject("error", f"UAV {q + 1}: {type(exc).__name__}: {exc}")

    def _on_truth(self, q: int, msg: UavState) -> None:
        xy = self._planner_state(msg)
        if not np.all(np.isfinite(xy)):  # a NaN must not reach the MPC through the oracle either
            return
        if self.lockstep:  # the step of tick k takes the truth stamped t_k
            self.truth_arrived[q][stamp_ns(msg.header.stamp)] = xy
            self.on_arrival()
        else:
            self._truth[q] = xy

    def take_truth(self, stamp: int) -> bool:
        """Lockstep: the oracle's truth is every UAV's of ``stamp`` ns (older ones go); False until all arrived."""
        if not all(stamp in arrived for arrived in self.truth_arrived):
            return False
        for q, arrived in enumerate(self.truth_arrived):
            self._truth[q] = arrived.pop(stamp)
            for old in [s for s in arrived if s < stamp]:
                del arrived[old]
        return True

    def rejected_total(self) -> int:
        """What ``GroundDiagnostics.rejected_messages`` reports: every drop except reordering."""
        return self.rejects.total(excluding=NOT_REJECTED) + self.core.rejected

    def _log_reject_counts(self) -> None:
        counts = self.rejects.nonzero()
        if counts != self._logged_counts:
            self._logged_counts = counts
            self._log.info(f"input validation: {self.rejected_total()} state messages rejected; per reason {counts}")

    # -- the control step --------------------------------------------------------------
    def _on_tick(self) -> None:
        self.control_step(self._now())

    def control_step(self, now: float) -> list[int]:
        """The control step at ``now``: plans out, then learning; the UAVs a plan went to (in order)."""
        oracle = self.core.needs_truth
        if oracle and not np.all(np.isfinite(self._truth)):
            return []  # the oracle waits for every UAV's ground truth
        try:
            step = self.core.step(now, self._truth if oracle else None)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            # Skip this step (the vehicles' buffers bridge it) rather than stop the station.
            self._log.error(f"control step failed, skipped: {exc}", throttle_duration_sec=5.0)
            return []
        if step is None:
            return []
        if self.trainer.poll(now):
            self._learner_update_s = now
        stamp = self._stamp(now)
        for q, pub in enumerate(self.control_pubs):
            pub.publish(gm.control_sequence(step, q, self._seq[q], stamp, self.config.control_period))
            self._seq[q] += 1
        self._publish_diagnostics(stamp, step)
        self._last_step = step
        self._publish_paths(stamp, step)
        if self.core.train_pending():  # after the plans are out: learning never delays them
            self._learner_update_s = now
        return list(range(1, self.config.n_uav + 1))

    def _publish_diagnostics(self, stamp: Any, step: GroundStep) -> None:
        msg = GroundDiagnostics(
            step=step.step, mpc_status=step.status, solve_time_ms=step.solve_time_s * 1e3,
            mpc_iterations=int(step.iterations), compensation_mode=self.config.compensation,
            learner_samples=int(self.core.learner_samples), learner_last_update=self._stamp(self._learner_update_s),
            learner_update_time_ms=self.core.last_learner_update_s * 1e3,
            uav_ids=list(range(1, self.config.n_uav + 1)), estimate_x=step.estimates[:, 0].tolist(),
            estimate_y=step.estimates[:, 1].tolist(), observation_age=step.observation_age_s.tolist(),
            active=[bool(a) for a in step.active], rejected_messages=self.rejected_total(),
            estimator_fallbacks=int(self.core.estimator_fallbacks))
        msg.header.stamp = stamp
        msg.header.frame_id = gm.FRAME_ID
        self._diag_pub.publish(msg)

    def _publish_ros_diagnostics(self) -> None:
        """/diagnostics: the MPC and learner (hardware_id ``ground``), and each UAV's observation (``uav<i>``)."""
        name = self.node.get_fully_qualified_name().lstrip("/")
        values = [("steps", self.core.step_count), ("compensation", self.config.compensation),
                  ("learner_samples", int(self.core.learner_samples)),
                  ("learner_last_update", f"{self._learner_update_s:.3f}"),
                  ("rejected_messages", self.rejected_total())]
        step = self._last_step
        statuses = [gm.mpc_status(name, step, values), *(gm.uav_statuses(name, step) if step is not None else ())]
        self._ros_diag_pub.publish(gm.diagnostic_array(self._stamp(self._now()), statuses))

    def _publish_paths(self, stamp: Any, step: GroundStep) -> None:
        if step.step % PATH_EVERY:
            return
        for q, pub in enumerate(self._path_pubs):
            self._paths[q].append(gm.pose(stamp, step.estimates[q]))
            pub.publish(gm.path(stamp, self._paths[q]))
        self._ref_pub.publish(gm.path(stamp, [gm.pose(stamp, point) for point in step.reference[:, 0, :]]))
        self._marker_pub.publish(gm.markers(stamp, step.estimates, step.reference[0]))

    def stop(self) -> str:
        """Finish the learner update in flight, save the checkpoint; the ``stopping:`` summary."""
        self.trainer.finish()
        return (f"{self.core.step_count} steps, {self.rejected_total()} state messages rejected "
                f"{self.rejects.nonzero() or ''}, learner samples {self.core.learner_samples}, "
                f"estimator fallbacks {self.core.estimator_fallbacks}")


def main(args: list[str] | None = None) -> int:
    """Console script ``ground_station``."""
    participants: list[GroundLockstep] = []  # kept for the node's life

    def start(node: Node, configs: tuple[GroundConfig, GroundNodeSettings]) -> GroundStation:
        station = GroundStation(node, configs)
        if station.lockstep:
            participants.append(GroundLockstep(station))
        return station

    return run_node(NODE_NAME, list(sys.argv if args is None else args), ground_config_from_parameters, start,
                    GroundStation.stop, GROUND_PARAMETERS, ground_extra_parameter, live=GroundStation.retune,
                    lockstep=True)


if __name__ == "__main__":
    sys.exit(main())
