"""The ground station's control step, shared by the ROS node and the simulator.

The planner feeds back the state its model describes (``planner_state``,
default ``reference``: each UAV's trajectory reference x*, which the planning
model x(k+1) = x(k) + v u(k) is a model of; ``position``: the measured
position). Every control step k, from the first one on,

1. takes each UAV's newest delayed observation y(k | k - tau_d) of that
   state, with tau_d the age of its measurement stamp; until a UAV's first
   observation arrives, its known start state (``initial_positions``,
   stamped at the first step) stands in, the same for every method, so no
   method waits for the first delayed packet;
2. forms the linear compensation gamma_k (eq. 4) from the station's own input
   history and the estimate x_hat = g(y) (eq. 11) in the configured mode;
3. solves the joint MPC (eq. 5) from x_hat towards the reference;
4. returns one planned input sequence per UAV.

Training pairs for the learner are formed here too: the (y_k, gamma_k) of
step k wait until the UAV's own state measured at time k arrives through the
same downlink, which gives the target x_k - (y_k + gamma_k) (Sec. V). No
side channel is needed.

A UAV whose newest observation is older than ``stale_timeout_s`` is held out
of the MPC (its row gets a zero plan) until its states resume. Steps that run
late because the station itself stalled (scheduling, a pause of the process)
run before the observations that queued meanwhile are taken (rclpy serves
timers first, and hands them over oldest first), so the station's own
lateness (the part of a gap between steps over two periods, less one
period) is discounted from each UAV's age until that UAV's accepted stamps
have advanced as much; without that every UAV would look stale after a
stall. The cost: a UAV that died during a stall is detected that much later,
and while every step runs over two periods late, detection takes
``stale_timeout_s / period`` steps rather than ``stale_timeout_s``.

Input validation: what the station receives is checked and classified by
:mod:`netuav_ground.observations` (:func:`~netuav_ground.observations.check_observation`)
and :meth:`GroundStationCore.offer_observation`.
Whatever reaches :meth:`GroundStationCore.step` is finite, and a non-finite
estimate or plan is replaced before it can reach OSQP or a vehicle.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .compensation import InputHistory, StateEstimator, TrainingPairCollector, linear_compensation
from .estimator_api import Observation
from .estimators import own_parameters
from .features import EXTRA_DIM
from .ground_config import GroundConfig
from .mpc import JointMPC
from .observations import ObservationOutcome

__all__ = ["GroundStationCore", "GroundStep"]



@dataclass
class GroundStep:
    """The outcome of one control step."""

    time_s: float
    step: int
    plans: np.ndarray  # (Nu, N, 2) planned inputs u(k+j-1|k)
    estimates: np.ndarray  # (N, 2) x_hat(k)
    observations: np.ndarray  # (N, 2) the delayed y used
    observation_age_s: np.ndarray  # (N,) tau_d
    reference: np.ndarray  # (Np, N, 2)
    active: np.ndarray  # (N,) bool
    status: str
    solve_time_s: float
    iterations: int
    estimator_time_s: float = 0.0  # wall time of every UAV's estimate this step


class GroundStationCore:
    """Estimator, learner and joint MPC of the ground station (ROS-free).

    Parameters
    ----------
    config : GroundConfig
        Configuration; validated on construction.
    """

    def __init__(self, config: GroundConfig) -> None:
        self.config = config
        n = config.n_uav
        self.mpc = JointMPC(config.mpc)
        self.history = InputHistory(n, config.mpc.horizon + 64)
        self._input_times: deque[float] = deque(maxlen=self.history.length)  # newest first, as the history
        self.plan_history = InputHistory(n, self.history.length, steps=config.mpc.control_horizon)
        # Built per (method, its parameters) and kept, so switching the method
        # live and back finds what it had learned.
        self._estimator_sets: dict[tuple[str, tuple[tuple[str, Any], ...]], list[StateEstimator]] = {}
        self.estimators = self._estimators_for(config)
        self.collectors = self._new_collectors()
        self._obs_stamp = np.full(n, -np.inf)
        self._obs_pos = config.start_state.copy()
        # Until its first observation, a UAV's start state stands in, stamped at the first step.
        self._start_known = np.full(n, bool(config.initial_state_known))
        self._first_step_s = -math.inf
        self._obs_extra = np.zeros((n, EXTRA_DIM))  # observed velocity and applied input
        self._u_prev = np.zeros((n, 2))
        self._last_step_s = -math.inf
        self._stall_discount_s = np.zeros(n)  # the station's own lateness not yet made up by newer stamps
        self.step_count = 0
        self.rejected = 0  # malformed observations
        self.duplicates = 0  # observations with the stamp of the newest held one
        self.reordered = 0  # observations older than the newest held one (learner only)
        self.nonfinite_replaced = 0  # non-finite plans replaced before use
        self.last_train_time_s = 0.0  # wall time of the last train_pending call
        self.last_learner_update_s = 0.0
        self.learner_updates = 0  # pairs learned one by one (online, train_every_step)
        self.learning = True  # False: matched pairs are dropped (a test episode learns nothing)

    def retune(self, config: GroundConfig) -> None:
        """Take ``config``'s MPC weights and bounds, stale timeout and method from the next step on.

        The fleet size, horizons, planning model and reference must be what
        the core was built with. The observations,
        the input history and the pending training pairs are kept across a
        change of method; a method used before comes back with what it had
        learned, a new one starts empty.
        """
        def fixed(c: GroundConfig) -> tuple[Any, ...]:
            return (c.mpc.n_uav, c.mpc.horizon, c.mpc.control_horizon, c.mpc.model, c.reference,
                    c.planner_state, c.initial_positions, c.initial_state_known)

        if fixed(config) != fixed(self.config):
            raise ValueError("only the MPC weights and bounds, stale_timeout, compensation and its estimator.* "
                             "parameters can change while running")
        estimators = self._estimators_for(config)  # builds (and validates) a new method before anything changes
        if config.mpc != self.config.mpc:
            self.mpc = JointMPC(config.mpc)
        self.estimators = estimators
        self.config = config

    @property
    def needs_truth(self) -> bool:
        """The method needs the true current state at every step (the oracle)."""
        return bool(self.estimators and self.estimators[0].needs_truth)

    def _estimators_for(self, config: GroundConfig) -> list[StateEstimator]:
        # Keyed on the method's own settings: a key only another method declares is not a new learner.
        own = own_parameters(config.compensation, config.estimator_params)
        key = (config.compensation, tuple(sorted((k, repr(v)) for k, v in own.items())))
        if key not in self._estimator_sets:
            self._estimator_sets[key] = [
                StateEstimator(config.compensation, config.mpc.model, uav_index=q, config=config.estimator_config)
                for q in range(config.n_uav)]
        return self._estimator_sets[key]

    def _new_collectors(self) -> list[TrainingPairCollector]:
        # Pairs match within half a control period; a pair waits at most for
        # the slowest downlink the learner can still use.
        period = self.config.control_period
        return [TrainingPairCollector(tolerance_s=period / 2, max_age_s=30.0) for _ in range(self.config.n_uav)]

    # -- inputs -------------------------------------------------------------
    def on_observation(self, uav_index: int, stamp_s: float, position_xy: np.ndarray,
                       extra: np.ndarray | None = None) -> bool:
        """Take one delayed observation of UAV ``uav_index`` (0-based).

        Returns False when it is malformed (counted in :attr:`rejected`), a
        duplicate or older than the newest one already held; a late
        observation still feeds the learner. See :meth:`offer_observation`.
        """
        return self.offer_observation(uav_index, stamp_s, position_xy, extra) is ObservationOutcome.ACCEPTED

    def offer_observation(self, uav_index: int, stamp_s: float, position_xy: np.ndarray,
                          extra: np.ndarray | None = None) -> ObservationOutcome:
        """Like :meth:`on_observation`, but say what happened.

        ``extra`` is the observed (vx, vy, ux, uy): velocity and applied input
        of the same message, for the ``extended`` feature set (zeros if None).

        Returns
        -------
        ObservationOutcome
            ``ACCEPTED`` (now the newest observation), ``REORDERED`` (older
            than the newest: used for learning only), ``DUPLICATE`` (same
            stamp as the newest: ignored) or ``MALFORMED`` (bad index, shape
            or non-finite values: ignored, counted in :attr:`rejected`).
        """
        try:
            pos = np.asarray(position_xy, dtype=float)
            ext = np.zeros(EXTRA_DIM) if extra is None else np.asarray(extra, dtype=float)
            stamp_s = float(stamp_s)
        except (TypeError, ValueError):
            self.rejected += 1
            return ObservationOutcome.MALFORMED
        if not (0 <= uav_index < self.config.n_uav) or pos.shape != (2,) or not np.all(np.isfinite(pos)) \
                or ext.shape != (EXTRA_DIM,) or not np.all(np.isfinite(ext)) or not math.isfinite(stamp_s):
            self.rejected += 1
            return ObservationOutcome.MALFORMED
        if stamp_s == self._obs_stamp[uav_index]:
            self.duplicates += 1
            return ObservationOutcome.DUPLICATE
        for y, gamma, extra_k, x_true in self.collectors[uav_index].match(stamp_s, pos):
            if self.learning:
                self.estimators[uav_index].add_training_pair(y, gamma, x_true, extra_k)
        if stamp_s < self._obs_stamp[uav_index]:
            self.reordered += 1
            return ObservationOutcome.REORDERED  # keep the newest observation
        # The queued observations arrive oldest first, and a step may run
        # between two of them: the discount shrinks by what the stamps
        # advance, so the UAV's age as judged never drops before they catch up.
        advance = stamp_s - self._obs_stamp[uav_index]  # inf for the first observation
        self._stall_discount_s[uav_index] = max(0.0, self._stall_discount_s[uav_index] - advance)
        self._obs_stamp[uav_index] = stamp_s
        self._start_known[uav_index] = False
        self._obs_pos[uav_index] = pos
        self._obs_extra[uav_index] = ext
        return ObservationOutcome.ACCEPTED

    def ready(self) -> bool:
        """True once every UAV has an observation or its known start state."""
        return bool(np.all(np.isfinite(self._obs_stamp) | self._start_known))

    def reset_observations(self, from_start: bool = False) -> None:
        """Forget observations and plans, keep what was learned.

        ``from_start``: a new episode from the known start states (they stand
        in until the first observations); otherwise (a clock jump mid-flight)
        planning resumes once every UAV is observed again.
        """
        self._obs_stamp[:] = -np.inf
        self._start_known[:] = from_start
        self._first_step_s = -math.inf
        if from_start:
            self._obs_pos[:] = self.config.start_state
            self._obs_extra[:] = 0.0  # at rest at the start: no velocity, no input applied yet
        self._last_step_s = -math.inf
        self._stall_discount_s[:] = 0.0
        self._u_prev[:] = 0.0
        self.history = InputHistory(self.config.n_uav, self.config.mpc.horizon + 64)
        self._input_times.clear()
        self.plan_history = InputHistory(self.config.n_uav, self.history.length, steps=self.config.mpc.control_horizon)
        self.mpc.reset()
        self.collectors = self._new_collectors()

    def on_clock_jump(self, delta_s: float) -> str:
        """The clock jumped by ``delta_s``.

        Backwards (a looping or restarted player): every observation, plan
        and pending training pair is stamped on the old timeline, so they are
        forgotten (:meth:`reset_observations`; the learner keeps what it
        learned) and planning resumes once every UAV is observed again.
        Forwards: a gap; the jump is not taken as the station's own lateness,
        so UAVs whose observations are now old go stale as after any gap.
        """
        if delta_s < 0.0:
            self.reset_observations()
            return "observations, plans and pending training pairs reset"
        self._last_step_s = -math.inf
        return "treated as a gap"

    # -- the control step ------------------------------------------------------
    def _own_lateness(self, now_s: float) -> float:
        """How late this step is after a stall of the station (0 for jitter under two periods)."""
        period = self.config.control_period
        since_last = now_s - self._last_step_s
        self._last_step_s = now_s
        return since_last - period if math.isfinite(since_last) and since_last > 2 * period else 0.0

    def step(self, now_s: float, true_positions: np.ndarray | None = None) -> GroundStep | None:
        """Run control step k at ``now_s``; None while a UAV has neither an observation nor a known start.

        ``true_positions`` (N, 2), the UAVs' true planner state now (see
        ``planner_state``), is needed by a method with ``needs_truth`` only,
        the ``oracle`` (elsewhere ignored).
        """
        if not self.ready():
            return None
        cfg = self.config
        truth = None
        if self.needs_truth:
            if true_positions is None:
                raise ValueError("oracle compensation needs the UAVs' true planner states at every step")
            truth = np.asarray(true_positions, dtype=float)
            if truth.shape != (cfg.n_uav, 2) or not np.all(np.isfinite(truth)):
                raise ValueError(f"true_positions must be finite of shape ({cfg.n_uav}, 2), got {truth.shape}")
        n = cfg.n_uav
        if not math.isfinite(self._first_step_s):
            self._first_step_s = now_s
        # A UAV not observed yet is known to be at its start since the first step.
        stamps = np.where(np.isfinite(self._obs_stamp), self._obs_stamp, self._first_step_s)
        ages = now_s - stamps
        self._stall_discount_s += self._own_lateness(now_s)
        active = ages - self._stall_discount_s <= cfg.stale_timeout_s
        history = self.history.as_array()
        history.flags.writeable = False  # the methods see it, none may change it
        input_times = np.fromiter(self._input_times, dtype=float, count=len(self._input_times))
        input_times.flags.writeable = False
        plans_sent = self.plan_history.view()
        estimates = self._obs_pos.copy()
        t0 = time.perf_counter()
        for q in range(n):
            age = max(ages[q], 0.0)
            gamma = linear_compensation(history[:, q, :], age, cfg.mpc.model)
            gamma.flags.writeable = False
            y = self._obs_pos[q].copy()
            y.flags.writeable = False
            extra = self._obs_extra[q].copy()
            extra.flags.writeable = False
            # The method's estimate, or y + gamma if it fails: nothing non-finite reaches OSQP.
            estimates[q] = self.estimators[q].estimate_observation(Observation(
                y=y, stamp_s=float(stamps[q]), age_s=age, now_s=now_s, gamma=gamma, extra=extra,
                inputs=history[:, q, :], input_times_s=input_times, control_period=cfg.control_period,
                plans=plans_sent[:, :, q, :], truth=None if truth is None else truth[q]))
            if active[q]:
                self.collectors[q].record(now_s, y, gamma, self._obs_extra[q])
        estimator_time = time.perf_counter() - t0
        reference = cfg.reference.horizon(now_s, cfg.mpc.horizon, cfg.control_period, n)
        # A stale UAV is frozen in the joint problem: it tracks its own estimate.
        ref = np.where(active[None, :, None], reference, estimates[None, :, :])
        plans = self.mpc.solve(np.clip(estimates, -cfg.mpc.state_bound, cfg.mpc.state_bound), ref, self._u_prev)
        fallback = self.mpc.used_fallback
        if not np.all(np.isfinite(plans)):  # never send (or remember) a non-finite plan
            self.nonfinite_replaced += 1
            plans = np.zeros_like(plans)
            fallback = True
        plans[:, ~active, :] = 0.0
        self._u_prev = plans[0].copy()
        self.history.push(plans[0])
        self.plan_history.push(plans)
        self._input_times.appendleft(now_s)
        result = GroundStep(
            time_s=now_s, step=self.step_count, plans=plans, estimates=estimates,
            observations=self._obs_pos.copy(), observation_age_s=ages, reference=reference, active=active,
            status="fallback" if fallback else self.mpc.status,
            solve_time_s=self.mpc.solve_time_s, iterations=self.mpc.iterations, estimator_time_s=estimator_time)
        self.step_count += 1
        return result

    def train_pending(self) -> int:
        """Online, pair by pair: learn the pairs matched since the last call; returns how many.

        The owner calls it after a step's plans are out (the node after
        publishing them), so learning never delays a plan.
        """
        learned = 0
        t0 = time.perf_counter()
        for estimator in self.estimators:
            n = estimator.train_pending()
            if n:
                learned += n
                self.last_learner_update_s = estimator.last_update_time_s
        self.last_train_time_s = time.perf_counter() - t0
        self.learner_updates += learned
        return learned

    def end_episode(self) -> None:
        """Train the batch/online learners on the episode's pairs (paper's iterations)."""
        job = self.episode_job()
        if job is not None:
            self.install_episode(job())

    def episode_job(self) -> Callable[[], list[tuple[StateEstimator, Any, float]]] | None:
        """The episode's training of every UAV's learner as one job (None: nothing to learn).

        The job may run in another thread while control steps go on with the
        current learners (see :meth:`StateEstimator.episode_job`); hand its
        result to :meth:`install_episode`.
        """
        jobs = [(e, job) for e in self.estimators if (job := e.episode_job()) is not None]
        if not jobs:
            return None

        def run() -> list[tuple[StateEstimator, Any, float]]:
            return [(e, *job()) for e, job in jobs]

        return run

    def install_episode(self, results: list[tuple[StateEstimator, Any, float]]) -> None:
        """Install the learners an :meth:`episode_job` trained (into the estimators it was made for)."""
        for estimator, learner, seconds in results:
            estimator.install_learner(learner, seconds)
        self.last_learner_update_s = sum(seconds for _e, _l, seconds in results)

    @property
    def learner_samples(self) -> int:
        """Training samples the learners hold, summed over UAVs."""
        return sum(e.sample_count for e in self.estimators)

    @property
    def estimator_fallbacks(self) -> int:
        """Estimates replaced by linear compensation because the method failed, summed over UAVs."""
        return sum(e.fallbacks for e in self.estimators)

    @property
    def estimator_training_errors(self) -> int:
        """Training calls of the method that raised, summed over UAVs."""
        return sum(e.training_errors for e in self.estimators)
