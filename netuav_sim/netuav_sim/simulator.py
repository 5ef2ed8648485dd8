"""In-process closed-loop simulator: the whole node graph on one simulated clock.

The same core objects as the ROS nodes (the ground station's
:class:`~netuav_ground.ground_core.GroundStationCore`, each vehicle's
:class:`~netuav_vehicle.vehicle_core.VehicleCore` on pybullet, and the relay's
:class:`~netuav_netem.relay_core.RelayCore`, one per direction) run in one process, stepped by one
simulated clock, so a run is deterministic for a seed and far faster than
real time.

Order within control tick k (t = k T), chosen so that zero delay means the
same tick:

1. every vehicle measures its state at t (its position and its trajectory
   reference x*) and sends it down its downlink;
2. observations whose release time is <= t reach the ground station, as the
   planner state it is configured for (``planner_state``);
3. the ground station runs its control step at t (the ``oracle`` mode is
   handed the true planner states of step 1) and sends each UAV its sequence
   up its uplink; then the online learner learns the pairs matched in step 2
   (after the plans are out, as in the node);
4. sequences whose release time is <= t reach the vehicles' buffers;
5. every vehicle picks its input for t from its buffer (its setpoint moves);
6. physics advances to t + T (physics_hz * T steps).

Packets are released at the first tick at or after their release time. That
loses nothing: the ground station and the buffers only act at ticks, and the
buffer measures the uplink delay from the sequence's stamp, not its arrival.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netuav_ground.ground_core import GroundStationCore
from netuav_ground.parameters import ground_config_from_parameters
from netuav_netem.ns3_links import open_ns3_links, send_packet
from netuav_netem.relay_config import relay_config_from_parameters
from netuav_netem.relay_core import Packet, RelayCore
from netuav_vehicle.parameters import vehicle_config_from_parameters
from netuav_vehicle.quadrotor import QuadrotorWorld
from netuav_vehicle.vehicle_core import VehicleCore
from netuav_vehicle.wind import WindModel

from .scenario import Scenario
from .wire_size import control_sequence_size, uav_state_size

__all__ = ["Simulator", "EpisodeResult"]

# Tick times are k * T in floating point: a packet due exactly at a tick
# (zero delay, or a delay of whole periods) must not slip to the next one.
_CLOCK_EPS = 1e-9


def _record_delay(delays: list[list[float]]) -> Callable[[Packet[Any]], None]:
    """A core's ``on_held``: each held packet's delay goes to its UAV's list, in the order they are held."""
    def on(packet: Packet[Any]) -> None:
        delays[packet.link.uav_id - 1].append(packet.delay_s)
    return on


@dataclass
class EpisodeResult:
    """Time series of one simulated episode (K control ticks, N UAVs)."""

    times: np.ndarray  # (K,) s
    reference: np.ndarray  # (K, 2) r(t), m
    positions: np.ndarray  # (K, N, 3) true positions, m
    estimates: np.ndarray  # (K, N, 2) ground station's x_hat of the planner state; NaN before it started
    applied_inputs: np.ndarray  # (K, N, 2) input each UAV applied
    buffer_index: np.ndarray  # (K, N) 1-based element used, 0 in failsafe
    failsafe: np.ndarray  # (K, N) bool
    solve_time_s: np.ndarray  # (K,) MPC step time, NaN when it did not run
    mpc_status: list[str]
    learner_samples: np.ndarray  # (K,)
    observation_age_s: np.ndarray  # (K, N) age of the observation each step used, s; NaN before it started
    uplink_delays: list[list[float]]  # per UAV, sampled delays of sent packets, s
    downlink_delays: list[list[float]]
    wall_time_s: float = 0.0
    episode: int = 0
    # (K,) wall time of the compensation per tick, s: every UAV's estimate plus the
    # learning after the step (train_pending); NaN when the station did not step
    estimator_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # (K, N, 2) each UAV's trajectory reference x*, m (what its position controller tracked)
    references: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2)))
    planner_state: str = "reference"  # what the ground station fed back: reference or position

    @property
    def planner_states(self) -> np.ndarray:
        """The true planner state (K, N, 2): the quantity the estimates estimate and the oracle is handed, m."""
        return self.references if self.planner_state == "reference" else self.positions[:, :, :2]

    @property
    def duration_s(self) -> float:
        return float(self.times[-1] - self.times[0]) + float(self.times[1] - self.times[0]) if len(self.times) > 1 \
            else 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def tracking_error_per_step(self) -> np.ndarray:
        """Mean over UAVs of the x-y distance of the position to the reference, per tick (K,)."""
        return np.linalg.norm(self.positions[:, :, :2] - self.reference[:, None, :], axis=2).mean(axis=1)

    def tracking_error(self) -> float:
        """The paper's tracking/training error of the positions, per time step: mean over ticks and UAVs, m."""
        return float(self.tracking_error_per_step().mean())

    def planner_tracking_error(self) -> float:
        """The same error of the planner state ``||x* - r||`` (the position's with ``planner_state: position``), m.

        This is what delay compensation acts on: the oracle, handed the true
        planner state, bounds it.
        """
        return float(np.linalg.norm(self.planner_states - self.reference[:, None, :], axis=2).mean())

    def input_chattering(self) -> float:
        """Mean |delta u| of the applied inputs over ticks, axes and UAVs."""
        return float(np.abs(np.diff(self.applied_inputs, axis=0)).mean())

    def estimation_error(self) -> float:
        """Mean over the steps that ran and the UAVs of ``|x_hat - x|`` (x-y, x the planner state), m."""
        ran = np.isfinite(self.estimates[:, 0, 0])
        return float(np.linalg.norm(self.estimates[ran] - self.planner_states[ran], axis=2).mean())

    def estimate_lead(self, min_speed_m_s: float = 0.05, phase: str = "all") -> float:
        """Mean lead of the estimate over the true planner state along its motion, m (0 for the oracle).

        ``(x_hat - x) . v / |v|`` with ``v`` the planner state's velocity (central differences), over
        the ticks and UAVs moving faster than ``min_speed_m_s``; NaN if none did. A positive lead is an
        estimate ahead of the state: it anticipates where the UAV goes, which can counter part of the
        uplink delay, something the true present state cannot do. ``phase`` keeps only the ticks where
        the speed falls (``decelerating``: the UAVs stopping at a waypoint, where a lead brakes early)
        or rises (``accelerating``).
        """
        if phase not in ("all", "decelerating", "accelerating"):
            raise ValueError(f"phase must be all, decelerating or accelerating, got {phase!r}")
        x = self.planner_states
        if len(self.times) < 3:
            return math.nan
        period = float(self.times[1] - self.times[0])
        v = np.gradient(x, period, axis=0)
        speed = np.linalg.norm(v, axis=2)
        use = (speed > min_speed_m_s) & np.isfinite(self.estimates[:, :, 0])
        if phase != "all":
            speed_change = np.gradient(speed, period, axis=0)
            use &= speed_change < 0.0 if phase == "decelerating" else speed_change > 0.0
        if not use.any():
            return math.nan
        along = np.einsum("knd,knd->kn", self.estimates - x, v) / np.where(use, speed, 1.0)
        return float(along[use].mean())

    def observation_ages(self) -> np.ndarray:
        """Ages of the observations the estimator used, every step and UAV (1-D), s."""
        ages = self.observation_age_s
        return ages[np.isfinite(ages)]

    def final_distance(self) -> np.ndarray:
        """Each UAV's final x-y distance to the reference (N,), m."""
        return np.linalg.norm(self.positions[-1, :, :2] - self.reference[-1], axis=1)


class Simulator:
    """Runs a scenario's closed loop in this process.

    Parameters
    ----------
    scenario : Scenario
        The scenario; its parameters are validated here, before anything runs.

    Notes
    -----
    The ground station (and so the learner) persists across episodes, as in
    the paper's training iterations; vehicles and links start afresh each
    episode, with link and wind random streams seeded from (seed, episode).
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.ground_config, self.ground_settings = ground_config_from_parameters(scenario.node_parameters("ground"))
        self.relay_config = relay_config_from_parameters(scenario.node_parameters("relay"), scenario.base_dir)
        n = self.ground_config.n_uav
        if self.relay_config.n_uav != n:
            raise ValueError(f"n_uav differs between ground ({n}) and relay ({self.relay_config.n_uav})")
        vehicle = scenario.node_parameters("vehicle")
        self.vehicle_configs = [vehicle_config_from_parameters({**vehicle, "uav_id": q + 1, "n_uav": n})
                                for q in range(n)]
        # One clock for the whole loop: the vehicles tick in lockstep with the ground station.
        if self.vehicle_configs[0].control_period != self.ground_config.control_period:
            raise ValueError(f"control_period differs between ground ({self.ground_config.control_period} s) "
                             f"and vehicle ({self.vehicle_configs[0].control_period} s)")
        # The ground station plans from the vehicles' start until it observes them: they must agree.
        for q, vc in enumerate(self.vehicle_configs):
            if tuple(vc.initial_position[:2]) != tuple(self.ground_config.start_state[q]):
                raise ValueError(f"initial_positions: UAV {q + 1} starts at {vc.initial_position[:2]} for the vehicles "
                                 f"but at {tuple(self.ground_config.start_state[q])} for the ground station; "
                                 "set initial_positions once, in the shared /** section")
        self.ground = GroundStationCore(self.ground_config)
        self.episode = 0

    def _episode_seed(self) -> int:
        state = np.random.SeedSequence([self.relay_config.seed, self.episode]).generate_state(1)
        return int(state[0])

    def run_episode(self, duration_s: float | None = None) -> EpisodeResult:
        """Simulate one episode from the initial positions; the learner carries over."""
        duration = self.scenario.duration_s if duration_s is None else float(duration_s)
        cfg = self.ground_config
        n, period = cfg.n_uav, cfg.control_period
        physics_hz = self.vehicle_configs[0].physics_hz
        substeps = int(round(physics_hz * period))
        ticks = int(round(duration / period))
        relay = dataclasses.replace(self.relay_config, seed=self._episode_seed())
        up_delays: list[list[float]] = [[] for _ in range(n)]
        down_delays: list[list[float]] = [[] for _ in range(n)]
        # What the relay does to the packets, one core (and release queue) per direction; no overload
        # guard (one packet per link and tick). An ns3 link has no LinkModel (None): its packets go
        # through the episode's one ns-3 channel.
        to_vehicles: RelayCore[tuple[int, float, np.ndarray, int]] = RelayCore(on_held=_record_delay(up_delays))
        to_ground: RelayCore[tuple[int, float, np.ndarray, np.ndarray]] = RelayCore(
            on_held=_record_delay(down_delays))
        uplinks = [to_vehicles.add_link(q + 1, "uplink", None if relay.uses_ns3(q + 1, "uplink")
                                        else relay.link(q + 1, "uplink")) for q in range(n)]
        downlinks = [to_ground.add_link(q + 1, "downlink", None if relay.uses_ns3(q + 1, "downlink")
                                        else relay.link(q + 1, "downlink")) for q in range(n)]
        self.ground.reset_observations(from_start=True)

        times = np.arange(ticks) * period
        reference = np.array([cfg.reference.at(t) for t in times])
        positions = np.zeros((ticks, n, 3))
        references = np.zeros((ticks, n, 2))
        use_reference = cfg.planner_state == "reference"
        estimates = np.full((ticks, n, 2), np.nan)
        applied = np.zeros((ticks, n, 2))
        index = np.zeros((ticks, n), dtype=int)
        failsafe = np.zeros((ticks, n), dtype=bool)
        solve = np.full(ticks, np.nan)
        status: list[str] = []
        samples = np.zeros(ticks, dtype=int)
        ages = np.full((ticks, n), np.nan)
        est_time = np.full(ticks, np.nan)

        net = open_ns3_links(relay, relay.seed)  # None, and no ns-3 import, without an ns3 link
        # What the nodes would send: the ns-3 channel carries packets of these sizes.
        state_bytes = uav_state_size() if net else 0
        control_bytes = control_sequence_size(cfg.mpc.control_horizon, cfg.mpc.horizon) if net else 0
        start = time.perf_counter()
        with net or contextlib.nullcontext(), QuadrotorWorld(physics_hz=physics_hz) as world:
            vehicles = [
                VehicleCore(vc.uav_id, world.add_vehicle(vc.params, vc.initial_position), vc.control_period,
                            vc.planning_gain, vc.altitude, vc.expected_length,
                            tracking=vc.tracking,
                            wind=WindModel(vc.wind, [relay.seed, vc.uav_id]) if vc.wind.enabled else None)
                for vc in self.vehicle_configs]
            for k, t in enumerate(times):
                if net is not None:  # lockstep: ns-3 catches up to t and delivers what arrived by then
                    net.advance(t)
                for q, vehicle in enumerate(vehicles):
                    m = vehicle.measure(t)
                    positions[k, q] = m.position
                    references[k, q] = m.setpoint[:2]
                    if net is not None:
                        net.move(q + 1, m.position)
                    extra = np.array((*m.velocity[:2], *m.applied_input))
                    observed = references[k, q] if use_reference else positions[k, q, :2]
                    send_packet(to_ground, downlinks[q], net, t, state_bytes, (q, m.stamp, observed.copy(), extra))
                for observation in to_ground.pop_due(t + _CLOCK_EPS):
                    to_ground.released(observation, t)
                    self.ground.on_observation(*observation.payload)
                step = self.ground.step(t, references[k] if use_reference else positions[k, :, :2])
                if step is not None:
                    estimates[k] = step.estimates
                    ages[k] = step.observation_age_s
                    solve[k] = step.solve_time_s
                    status.append(step.status)
                    for q in range(n):
                        send_packet(to_vehicles, uplinks[q], net, t, control_bytes,
                                    (q, t, step.plans[:, q, :].copy(), step.step))
                else:
                    status.append("waiting")
                self.ground.train_pending()
                if step is not None:
                    est_time[k] = step.estimator_time_s + self.ground.last_train_time_s
                for plan in to_vehicles.pop_due(t + _CLOCK_EPS):
                    to_vehicles.released(plan, t)
                    q, stamp, inputs, seq = plan.payload
                    vehicles[q].receive_sequence(stamp, inputs, seq)
                for q, vehicle in enumerate(vehicles):
                    report = vehicle.control_tick(t)
                    applied[k, q] = report.input
                    index[k, q] = report.index
                    failsafe[k, q] = report.failsafe
                samples[k] = self.ground.learner_samples
                world.step(substeps)
        wall = time.perf_counter() - start
        result = EpisodeResult(times, reference, positions, estimates, applied, index, failsafe, solve, status,
                               samples, ages, up_delays, down_delays, wall_time_s=wall, episode=self.episode,
                               estimator_time_s=est_time, references=references, planner_state=cfg.planner_state)
        self.episode += 1
        return result

    def end_episode(self) -> None:
        """Train the learners on the pairs gathered so far (one paper iteration)."""
        self.ground.end_episode()

    def run(self) -> list[EpisodeResult]:
        """The scenario's episodes, training after each one."""
        results = []
        for _ in range(self.scenario.episodes):
            results.append(self.run_episode())
            self.end_episode()
        return results
