"""ROS 2 node ``ground_station``: a thin rclpy adapter around GroundStationCore.

Topic names are relative to the node's namespace (the fleet's: ``/`` or
e.g. ``/fleet_a``). Subscribes to every UAV's delayed state
(``ground/uav<i>/state``; in the ``oracle`` mode also to its undelayed
``uav<i>/ground_truth``, the bound no compensation can beat), runs the joint
MPC at f_l on the ROS clock once all UAVs were observed, and publishes one
ControlSequence per UAV (``ground/uav<i>/control``), GroundDiagnostics
(``ground/diagnostics``) and, in frame ``world``, each UAV's estimated path
(``ground/uav<i>/estimated_path``, once per ``PATH_EVERY`` steps with the last
``PATH_LENGTH`` of those poses: 1 Hz, one minute) and the reference
(``ground/reference_path``, latched, 1 Hz) as nav_msgs/Path, and both as
visualization_msgs/MarkerArray (``ground/markers``, 1 Hz: a sphere per UAV at
its estimate and at its current reference point, z = 0).
Parameters: :data:`netuav_ground.parameters.GROUND_PARAMETERS`, declared with
descriptors; the MPC weights and bounds and ``stale_timeout`` change live
(validated; an invalid value is refused with its reason).

Learning: in ``online`` mode (with ``learner.train_every_step``, the
default) every training pair matched since the last step is learned right
after that step's plans are published, so learning never delays a plan;
``GroundDiagnostics.learner_last_update`` is the time of the latest update,
and ``learner.checkpoint`` is written every ``learner.episode_length``.
Batch (and per-episode online) learning runs once per
``learner.episode_length`` in a worker thread, and the checkpoint is written
when it is installed.

Input validation: every received UavState is checked with
:func:`~netuav_ground.ground_core.check_observation` (uav_id of the topic,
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

An invalid configuration (or an unreadable ``learner.checkpoint``) prints one
line ``ground_station: invalid configuration: ...`` and exits with code 2
before any topic is created.
"""

from __future__ import annotations

import math
import sys
import threading
from collections import Counter, deque
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from netuav_common.rclpy_node import (
    DATA_QOS,
    declare_specs,
    init_node_process,
    reliable_qos,
    spin_and_stop,
    watch_clock_jumps,
    watch_parameters,
)
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_msgs.msg import ControlSequence, GroundDiagnostics, UavState

from .ground_core import MAX_AGE_S, MAX_FUTURE_S, GroundStationCore, check_observation
from .parameters import GROUND_PARAMETERS, ground_config_from_parameters, ground_extra_parameter

# Deeper reader queue for the downlink: a burst must not overwrite states
# before validation has seen and counted them.
INPUT_QOS = reliable_qos(50)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
PATH_EVERY = 10  # steps between path poses and path messages: 1 Hz at f_l = 10 Hz
PATH_LENGTH = 60  # poses kept per estimated path: the last minute at one pose per second
#: Marker colours per UAV (matplotlib's tab10, as the evaluation's plots), cycled.
UAV_COLORS = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
              (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))
WARN_THROTTLE_S = 5.0  # at most one warning per reject reason per this many seconds
REJECT_LOG_PERIOD_S = 10.0  # per-reason counts logged this often while they change
DIAGNOSTICS_PERIOD_S = 1.0  # /diagnostics period, s

__all__ = ["GroundStationNode", "MAX_AGE_S", "MAX_FUTURE_S", "main"]


def _to_time(t: float) -> Time:
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def _seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class GroundStationNode(Node):
    """The ground station; configuration errors raise ValueError before any pub/sub exists."""

    def __init__(self) -> None:
        super().__init__("ground_station", automatically_declare_parameters_from_overrides=True)
        self.config, self.settings = ground_config_from_parameters(
            declare_specs(self, GROUND_PARAMETERS, ground_extra_parameter, validate=ground_config_from_parameters))
        self.core = GroundStationCore(self.config)
        n = self.config.n_uav
        self.rejected: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._t0 = self._now()
        self._next_episode = self.settings.episode_length_s
        self._trainer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="learner")
        self._training: Future | None = None
        self._restore_checkpoint()
        self._control_pubs = [self.create_publisher(ControlSequence, f"ground/uav{q + 1}/control", DATA_QOS)
                              for q in range(n)]
        self._path_pubs = [self.create_publisher(PathMsg, f"ground/uav{q + 1}/estimated_path", DATA_QOS)
                           for q in range(n)]
        self._paths: list[deque[PoseStamped]] = [deque(maxlen=PATH_LENGTH) for _ in range(n)]
        self._diag_pub = self.create_publisher(GroundDiagnostics, "ground/diagnostics", DATA_QOS)
        self._ref_pub = self.create_publisher(PathMsg, "ground/reference_path", LATCHED_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, "ground/markers", DATA_QOS)
        self._ros_diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        self._last_step = None
        for q in range(n):
            self.create_subscription(UavState, f"ground/uav{q + 1}/state",
                                     lambda msg, q=q: self._on_state(q, msg), INPUT_QOS)
        self._seq = [0] * n
        self._oracle = self.core.needs_truth  # the method needs the true state (the oracle)
        self._truth = np.full((n, 2), np.nan)  # oracle: newest ground truth per UAV
        if self._oracle:
            for q in range(n):
                self.create_subscription(UavState, f"uav{q + 1}/ground_truth",
                                         lambda msg, q=q: self._on_truth(q, msg), INPUT_QOS)
        self._learner_update_stamp = Time()
        self._logged_counts: dict[str, int] = {}
        self._warned_at: dict[str, float] = {}
        self.create_timer(self.config.control_period, self._on_tick)
        self.create_timer(REJECT_LOG_PERIOD_S, self._log_reject_counts)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_ros_diagnostics)
        self.get_logger().info(
            f"ground station: {n} UAVs, compensation {self.config.compensation}, "
            f"Np={self.config.mpc.horizon} Nu={self.config.mpc.control_horizon}, "
            f"f_l={1 / self.config.control_period:g} Hz")
        self._clock_jumps = watch_clock_jumps(self, self.on_clock_jump)

    def on_clock_jump(self, delta_s: float) -> str:
        """ROS time jumped (e.g. a looping player): reset the core; the episode clock goes on from the new time."""
        with self._lock:
            self._t0 += delta_s
            return self.core.on_clock_jump(delta_s)

    def retune(self, config: tuple, _changed: set[str]) -> None:
        """Apply a validated live parameter change (MPC weights and bounds, stale_timeout)."""
        with self._lock:
            self.core.retune(config[0])
            self.config = config[0]

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- learner checkpoint ---------------------------------------------------------
    def _restore_checkpoint(self) -> None:
        path = self.settings.checkpoint
        if not path or not Path(path).is_file():
            return
        try:
            with np.load(path, allow_pickle=False) as data:
                for q, estimator in enumerate(self.core.estimators):
                    state = {k.split("/", 1)[1]: data[k] for k in data.files if k.startswith(f"uav{q + 1}/")}
                    if state:
                        estimator.set_state(state)
        except Exception as exc:  # noqa: BLE001 - a corrupt or foreign file, whatever numpy raises
            raise ValueError(f"learner.checkpoint {path!r} cannot be restored ({type(exc).__name__}: {exc}); "
                             "allowed: an .npz this ground station wrote with the same compensation mode "
                             "and n_uav, or a path that does not exist yet") from exc
        self.get_logger().info(f"restored the learner from {path} ({self.core.learner_samples} samples)")

    def save_checkpoint(self) -> None:
        """Write every UAV's learner state to ``learner.checkpoint`` (if set)."""
        path = self.settings.checkpoint
        if not path:
            return
        arrays = {}
        for q, estimator in enumerate(self.core.estimators):
            for key, value in estimator.get_state().items():
                arrays[f"uav{q + 1}/{key}"] = np.asarray(value)
        tmp = f"{path}.tmp.npz"
        np.savez(tmp, **arrays)
        Path(tmp).replace(path)

    # -- callbacks -----------------------------------------------------------------
    def _reject(self, reason: str, detail: str) -> None:
        self.rejected[reason] += 1
        # Rate-limited per reason (rclpy's throttle is per call site, which
        # would let one reason hide all the others).
        now = self._now()
        if now - self._warned_at.get(reason, -math.inf) >= WARN_THROTTLE_S:
            self._warned_at[reason] = now
            self.get_logger().warning(f"dropped a state message ({reason}): {detail} "
                                      f"({self.rejected[reason]} {reason} so far)")

    def _on_state(self, q: int, msg: UavState) -> None:
        try:
            stamp = _seconds(msg.header.stamp)
            now = self._now()
            p, a, v = msg.position, msg.attitude, msg.velocity
            problem = check_observation(
                uav_id=msg.uav_id, expected_uav_id=q + 1, stamp_s=stamp, now_s=now, position=(p.x, p.y, p.z),
                other_fields=(a.x, a.y, a.z, v.x, v.y, v.z, *msg.applied_input, msg.uplink_delay),
                max_future_s=MAX_FUTURE_S, max_age_s=MAX_AGE_S)
            if problem is not None:
                return self._reject(*problem)
            extra = np.array((v.x, v.y, *msg.applied_input))
            with self._lock:
                outcome = self.core.offer_observation(q, stamp, np.array((p.x, p.y)), extra)
            if outcome == "duplicate":
                self._reject("duplicate", f"UAV {q + 1}: stamp {stamp:.3f} (seq {msg.seq}) was received already")
            elif outcome == "reordered":
                self.rejected["reordered"] += 1
            elif outcome == "malformed":
                self._reject("malformed", f"UAV {q + 1}: the core refused the observation")
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the station
            self._reject("error", f"UAV {q + 1}: {type(exc).__name__}: {exc}")

    def _on_truth(self, q: int, msg: UavState) -> None:
        xy = np.array((msg.position.x, msg.position.y), dtype=float)
        if np.all(np.isfinite(xy)):  # a NaN must not reach the MPC through the oracle either
            with self._lock:
                self._truth[q] = xy

    def reject_counts(self) -> dict[str, int]:
        """Dropped state messages per reason, plus ``reordered`` (used for learning only)."""
        return {k: v for k, v in sorted(self.rejected.items()) if v}

    def rejected_total(self) -> int:
        """What ``GroundDiagnostics.rejected_messages`` reports: every drop except reordering."""
        return int(sum(v for k, v in self.rejected.items() if k not in ("reordered", "malformed"))
                   + self.core.rejected)

    def _log_reject_counts(self) -> None:
        counts = self.reject_counts()
        if counts != self._logged_counts:
            self._logged_counts = counts
            self.get_logger().info(f"input validation: {self.rejected_total()} state messages rejected; "
                                   f"per reason {counts}")

    def _episode_training(self, now: float) -> None:
        """Start the episode's learner update off the control thread; install it when done.

        Training at the budget takes ~0.4 s per UAV; in a worker thread the
        control steps go on meanwhile with the current learners.
        """
        if self._training is not None and self._training.done():
            future, self._training = self._training, None
            try:
                self.core.install_episode(future.result())
                self._learner_update_stamp = _to_time(now)
                self.save_checkpoint()
            except (ValueError, OSError, np.linalg.LinAlgError) as exc:
                self.get_logger().error(f"learner update / checkpoint failed: {exc}")
        if self.settings.episode_length_s > 0 and now - self._t0 >= self._next_episode:
            self._next_episode += self.settings.episode_length_s
            if self._training is None and (job := self.core.episode_job()) is not None:
                self._training = self._trainer.submit(job)
            elif self._training is None and self.core.learner_samples:  # learning pair by pair: no job
                try:
                    self.save_checkpoint()
                except OSError as exc:
                    self.get_logger().error(f"learner checkpoint failed: {exc}")

    def finish_training(self) -> None:
        """At shutdown: wait for a learner update in flight and keep what it learned."""
        if self._training is not None:
            try:
                self.core.install_episode(self._training.result(timeout=60.0))
            except Exception as exc:  # noqa: BLE001 - shutting down; the checkpoint keeps the last good state
                print(f"[ground_station] last learner update lost: {exc}", file=sys.stderr, flush=True)
            self._training = None
        self._trainer.shutdown(wait=True, cancel_futures=True)

    def _on_tick(self) -> None:
        now = self._now()
        with self._lock:
            if self._oracle and not np.all(np.isfinite(self._truth)):
                return  # the oracle waits for every UAV's ground truth
            try:
                step = self.core.step(now, self._truth if self._oracle else None)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
                # Skip this step (the vehicles' buffers bridge it) rather than stop the station.
                self.get_logger().error(f"control step failed, skipped: {exc}", throttle_duration_sec=5.0)
                return
            if step is None:
                return
            self._episode_training(now)
        stamp = _to_time(now)
        period = self.config.control_period
        for q, pub in enumerate(self._control_pubs):
            msg = ControlSequence()
            msg.header.stamp = stamp
            msg.header.frame_id = "world"
            msg.uav_id = q + 1
            msg.seq = self._seq[q]
            msg.control_period = period
            msg.inputs_x = step.plans[:, q, 0].tolist()
            msg.inputs_y = step.plans[:, q, 1].tolist()
            msg.reference_x = step.reference[:, q, 0].tolist()
            msg.reference_y = step.reference[:, q, 1].tolist()
            pub.publish(msg)
            self._seq[q] += 1
        self._publish_diagnostics(stamp, step)
        self._last_step = step
        self._publish_paths(stamp, step)
        with self._lock:  # after the plans are out: learning never delays them
            if self.core.train_pending():
                self._learner_update_stamp = stamp

    def _publish_diagnostics(self, stamp: Time, step) -> None:
        msg = GroundDiagnostics()
        msg.header.stamp = stamp
        msg.header.frame_id = "world"
        msg.step = step.step
        msg.mpc_status = step.status
        msg.solve_time_ms = step.solve_time_s * 1e3
        msg.mpc_iterations = int(step.iterations)
        msg.compensation_mode = self.config.compensation
        msg.learner_samples = int(self.core.learner_samples)
        msg.learner_last_update = self._learner_update_stamp
        msg.learner_update_time_ms = self.core.last_learner_update_s * 1e3
        msg.uav_ids = list(range(1, self.config.n_uav + 1))
        msg.estimate_x = step.estimates[:, 0].tolist()
        msg.estimate_y = step.estimates[:, 1].tolist()
        msg.observation_age = step.observation_age_s.tolist()
        msg.active = [bool(a) for a in step.active]
        msg.rejected_messages = self.rejected_total()
        msg.estimator_fallbacks = int(self.core.estimator_fallbacks)
        self._diag_pub.publish(msg)

    def _publish_ros_diagnostics(self) -> None:
        """/diagnostics: the MPC and learner (hardware_id ``ground``), and each UAV's observation (``uav<i>``)."""
        name = self.get_fully_qualified_name().lstrip("/")
        step = self._last_step
        mpc = DiagnosticStatus(name=name, hardware_id="ground")
        if step is None:
            mpc.level, mpc.message = DiagnosticStatus.WARN, "waiting for every UAV's first observation"
            values: list[tuple[str, object]] = []
        else:
            solved = step.status in ("solved", "solved inaccurate")
            mpc.level = DiagnosticStatus.OK if solved else DiagnosticStatus.ERROR
            mpc.message = f"MPC {step.status}"
            values = [("mpc_status", step.status), ("solve_time_ms", f"{step.solve_time_s * 1e3:.3f}"),
                      ("stale_uavs", int(np.sum(~np.asarray(step.active))))]
        last = self._learner_update_stamp
        values += [("steps", self.core.step_count), ("compensation", self.config.compensation),
                   ("learner_samples", int(self.core.learner_samples)),
                   ("learner_last_update", f"{last.sec + last.nanosec * 1e-9:.3f}"),
                   ("rejected_messages", self.rejected_total())]
        mpc.values = [KeyValue(key=k, value=str(v)) for k, v in values]
        statuses = [mpc]
        if step is not None:
            for q in range(self.config.n_uav):
                active = bool(step.active[q])
                statuses.append(DiagnosticStatus(
                    name=f"{name}: uav{q + 1}", hardware_id=f"uav{q + 1}",
                    level=DiagnosticStatus.OK if active else DiagnosticStatus.WARN,
                    message="observed" if active else "stale: held out of the MPC",
                    values=[KeyValue(key="observation_age_s", value=f"{step.observation_age_s[q]:.3f}")]))
        array = DiagnosticArray(status=statuses)
        array.header.stamp = _to_time(self._now())
        self._ros_diag_pub.publish(array)

    def _publish_paths(self, stamp: Time, step) -> None:
        if step.step % PATH_EVERY:
            return
        for q, pub in enumerate(self._path_pubs):
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = "world"
            pose.pose.position.x, pose.pose.position.y = (float(v) for v in step.estimates[q])
            pose.pose.orientation.w = 1.0
            self._paths[q].append(pose)
            path = PathMsg()
            path.header.stamp = stamp
            path.header.frame_id = "world"
            path.poses = list(self._paths[q])
            pub.publish(path)
        ref = PathMsg()
        ref.header.stamp = stamp
        ref.header.frame_id = "world"
        for point in step.reference[:, 0, :]:
            pose = PoseStamped()
            pose.header = ref.header
            pose.pose.position.x, pose.pose.position.y = float(point[0]), float(point[1])
            pose.pose.orientation.w = 1.0
            ref.poses.append(pose)
        self._ref_pub.publish(ref)
        self._marker_pub.publish(_markers(stamp, step.estimates, step.reference[0]))


def _marker(stamp: Time, ns: str, uav_index: int, xy: np.ndarray, diameter: float, alpha: float) -> Marker:
    """A sphere in the x-y plane of ``world`` for UAV ``uav_index`` (0-based), in its colour."""
    marker = Marker(ns=ns, id=uav_index + 1, type=Marker.SPHERE, action=Marker.ADD)
    marker.header.stamp = stamp
    marker.header.frame_id = "world"
    marker.pose.position.x, marker.pose.position.y = float(xy[0]), float(xy[1])
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = diameter
    r, g, b = UAV_COLORS[uav_index % len(UAV_COLORS)]
    marker.color = ColorRGBA(r=r, g=g, b=b, a=alpha)
    return marker


def _markers(stamp: Time, estimates: np.ndarray, reference: np.ndarray) -> MarkerArray:
    """Each UAV's estimate (ns ``estimate``, solid) and current reference point (ns ``reference``, faint)."""
    return MarkerArray(markers=[
        *(_marker(stamp, "estimate", q, xy, 0.15, 1.0) for q, xy in enumerate(estimates)),
        *(_marker(stamp, "reference", q, xy, 0.3, 0.35) for q, xy in enumerate(reference))])


def main(args: list[str] | None = None) -> int:
    """Console script ``ground_station``."""
    request = init_node_process(args)
    try:
        node = GroundStationNode()
    except (ValueError, TypeError, KeyError, OSError) as exc:
        print(f"ground_station: invalid configuration: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    watch_parameters(node, ground_config_from_parameters, node.retune)

    def stop() -> str:
        node.finish_training()
        try:
            node.save_checkpoint()
        except OSError as exc:
            print(f"[ground_station] could not save learner.checkpoint: {exc}", file=sys.stderr, flush=True)
        return (f"{node.core.step_count} steps, {node.rejected_total()} state messages "
                f"rejected {node.reject_counts() or ''}, learner samples {node.core.learner_samples}, "
                f"estimator fallbacks {node.core.estimator_fallbacks}")

    return spin_and_stop(node, request, stop)


if __name__ == "__main__":
    sys.exit(main())
