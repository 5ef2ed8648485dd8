"""What sets the experiments: the configuration, the task, and the names of modes, vehicles and variants.

A leaf of the package: every other module of :mod:`netuav_paper` reads
its constants from here, so each set of modes is written once.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from netuav_ground.estimators import estimator_parameters, installed_estimators

__all__ = [
    "EXPERIMENTS",
    "FIG2_MODES",
    "NO_DELAY",
    "FIG2_FEATURE_VARIANTS",
    "FIG3_MODES",
    "MAP_MODES",
    "MISMATCHED",
    "MAP_VEHICLES",
    "PLANNER_STATES",
    "FIG4_REFERENCE",
    "LEARNING_MODES",
    "REFERENCE_MODES",
    "PROFILES",
    "LINK_ORDERS",
    "STEP_START",
    "STEP_TARGET",
    "WAYPOINT_TIMES",
    "WAYPOINT_POINTS",
    "PAPER_LEVEL_M",
    "ExperimentConfig",
    "Task",
    "extra_methods",
    "fig4_reference_is_fig3",
    "map_cells",
]


EXPERIMENTS = ("profiles", "fig1", "fig2", "fig3", "fig4", "map", "ages", "ns3")
FIG2_MODES = ("none", "linear", "batch", "online", "oracle")
NO_DELAY = "nodelay"  # the variant with zero delay both ways (linear compensation)
#: Beyond the paper: the online learner with other features (estimator.features, estimator.standardize).
FIG2_FEATURE_VARIANTS = {"online_extended": ("extended", False), "online_extended_standardized": ("extended", True)}
FIG3_MODES = ("batch", "online", "linear", "oracle")
MAP_MODES = ("linear", "oracle", "batch", "online")
#: The map's vehicles: each shipped profile flown by both UAVs with the default (smoothed) tracking, and
#: the two profiles with the mismatched tracking (a fixed position setpoint from the planning model).
MISMATCHED = "mismatched"
MAP_VEHICLES = ("crazyflie_agile", "crazyflie_sluggish", MISMATCHED)
PLANNER_STATES = ("reference", "position")
FIG4_REFERENCE = "online_2.5"  # Fig. 4's learner trained at the post-switch delay only: Fig. 3's online run
LEARNING_MODES = ("batch", "online")  # the LS-SVR's modes: the configuration's learner settings are theirs
_ONLINE = estimator_parameters("online")  # the learner's defaults are the online method's own
REFERENCE_MODES = ("linear", "oracle")  # gap closed is measured between them
PROFILES = ("crazyflie_agile", "crazyflie_sluggish")
LINK_ORDERS = ("independent", "fifo")
STEP_START = (0.0, 0.0)
STEP_TARGET = (2.0, -2.0)
WAYPOINT_TIMES = (0.0, 15.0, 30.0, 45.0)
WAYPOINT_POINTS = (2.0, -2.0, 4.0, 0.0, 2.0, 2.0, 0.0, 0.0)
PAPER_LEVEL_M = 0.4  # Fig. 4: "kept stable under 0.4 m training error"


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that sets the experiments' size (and so their run time).

    Parameters
    ----------
    seeds : tuple of int
        Experiment seeds; each (experiment, seed, variant) is one task.
    fig1_delays : tuple of float
        Uplink delay means of Fig. 1, s (variance ``delay_variance``; mean 0
        is a constant zero delay, see :func:`~netuav_paper.scenarios.gaussian_delay`).
    fig1_duration_s : float
        Episode length of Fig. 1, s.
    fig2_duration_s, fig2_train_episodes : float, int
        Waypoint episode length and training iterations of the learning
        modes of Fig. 2.
    fig3_duration_s, fig3_iterations : float, int
        Step episode length and training iterations of Fig. 3 (35 s at
        10 Hz gives about 300 training pairs per UAV and iteration, so a
        budget of 3000 fills in about 10 iterations, as in the paper, and 18
        keep it at the budget for 8). With as many iterations as Fig. 4 and
        the same episode length, Fig. 3's online run is also Fig. 4's
        reference learner, trained at the post-switch delay only (the same
        episodes: see :func:`fig4_reference_is_fig3`).
    fig4_duration_s, fig4_iterations_before, fig4_iterations_after : float, int, int
        Fig. 4: iterations with downlink N(1.5, 0.2), then with N(2.5, 0.2).
    map_delays : tuple of float
        Downlink means of the learning map, s.
    ns3_cells : tuple of str
        Cells of the map under the ns-3 802.11 channel, ``<distance m>/<UAVs>``
        (the ground station that far from the fleet's start), or
        ``gaussian/<UAVs>`` for the paper's delays with the same protocol.
    ns3_seeds : int
        Seeds of the ns-3 cells (1..ns3_seeds; each cell costs about twice a
        Gaussian one, and ns-3 is imported once per worker process).
    map_duration_s, map_train_episodes : float, int
        Waypoint episode length and training iterations of each map cell.
    map_seeds : int
        Seeds of the map cells (1..map_seeds).
    budget : int
        Online LS-SVR budget, per UAV (one learner per UAV): ``estimator.budget``.
    learner_c, learner_length_scale : float
        LS-SVR regularisation and RBF length scale: ``estimator.c``, ``estimator.length_scale``.
    train_every_step : bool
        Online learner updated at every pair (the paper) instead of once per iteration:
        ``estimator.train_every_step``.
    tracking : str
        How the vehicles turn planned inputs into the reference they track
        (``smoothed``: the default vehicles; ``mismatched``).
    planner_state : str
        What the ground station feeds back (``reference`` or ``position``).
    wind_mean_xy, wind_gust_std : tuple of float, float
        Seeded wind (m/s): constant part and gust standard deviation.
    delay_variance : float
        Variance of every Gaussian delay, s^2 (paper: 0.2).
    uplink_mean_s : float
        Uplink delay mean of Figs. 2-4, s (paper: 0.7).
    downlink_mean_s : float
        Downlink delay mean of Figs. 2-3, s (paper: 2.5).
    link_order : str
        ``independent`` (packets may overtake; the paper's figures) or ``fifo``.
    fig4_means_s : tuple of float
        Fig. 4's downlink means before and after the switch, s.
    test_episode : int
        Episode index of every test episode (common random numbers).
    recovery_window : int
        Pre-switch iterations that set Fig. 4's pre-switch level.
    """

    seeds: tuple[int, ...] = (1, 2, 3, 4, 5)
    fig1_delays: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)
    fig1_duration_s: float = 30.0
    fig2_duration_s: float = 60.0
    fig2_train_episodes: int = 6
    fig3_duration_s: float = 35.0
    fig3_iterations: int = 18
    fig4_duration_s: float = 35.0
    fig4_iterations_before: int = 10
    fig4_iterations_after: int = 8
    map_delays: tuple[float, ...] = (0.5, 1.5, 3.0)
    map_duration_s: float = 60.0
    map_train_episodes: int = 3
    ns3_cells: tuple[str, ...] = ("gaussian/2", "10/2", "55/2", "10/4")
    ns3_seeds: int = 3
    map_seeds: int = 3
    budget: int = _ONLINE["budget"].default
    learner_c: float = _ONLINE["c"].default
    learner_length_scale: float = _ONLINE["length_scale"].default
    train_every_step: bool = _ONLINE["train_every_step"].default
    tracking: str = "smoothed"
    planner_state: str = "reference"
    wind_mean_xy: tuple[float, float] = (0.0, 0.0)
    wind_gust_std: float = 0.0
    delay_variance: float = 0.2
    uplink_mean_s: float = 0.7
    downlink_mean_s: float = 2.5
    link_order: str = "independent"
    fig4_means_s: tuple[float, float] = (1.5, 2.5)
    test_episode: int = 1000
    recovery_window: int = 3

    @classmethod
    def full(cls, seeds: int = 5) -> ExperimentConfig:
        """The default run: ``seeds`` seeds (1..seeds), paper-sized experiments."""
        return cls(seeds=tuple(range(1, seeds + 1)))

    @classmethod
    def quick(cls, seeds: int = 2) -> ExperimentConfig:
        """A smoke-test run: short episodes, few iterations, a small budget."""
        return cls(seeds=tuple(range(1, seeds + 1)), fig1_duration_s=15.0, fig1_delays=(0.0, 1.0),
                   fig2_duration_s=20.0, fig2_train_episodes=2, fig3_duration_s=12.0, fig3_iterations=6,
                   fig4_duration_s=12.0, fig4_iterations_before=3, fig4_iterations_after=3, map_delays=(1.0,),
                   map_duration_s=15.0, map_train_episodes=1, map_seeds=2, budget=60, recovery_window=2,
                   ns3_cells=())  # ns-3's import (11-17 s per process) would dominate a quick run

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)


@dataclass(frozen=True)
class Task:
    """One unit of work: experiment, seed, variant (delay mean, mode or map cell)."""

    experiment: str
    seed: int
    variant: str
    config: ExperimentConfig = field(default_factory=ExperimentConfig)

    @property
    def label(self) -> str:
        return f"{self.experiment} {self.variant} seed {self.seed}"

    def cost(self) -> float:
        """Rough relative cost, to start the longest tasks first."""
        c = self.config
        learning = self.variant.startswith(LEARNING_MODES)
        if self.experiment == "fig1":
            return c.fig1_duration_s
        if self.experiment == "fig2":
            return c.fig2_duration_s * (1 + (c.fig2_train_episodes if learning else 0))
        if self.experiment == "fig3":
            return c.fig3_duration_s * (c.fig3_iterations + 2) * (3.0 if self.variant == "batch" else
                                                                  2.0 if learning else 1.0)
        if self.experiment == "map":
            return c.map_duration_s * (2 * c.map_train_episodes + 4) * 1.5
        if self.experiment == "ns3":
            return c.map_duration_s * (2 * c.map_train_episodes + 4) * 2.5 * int(self.variant.split("/")[1]) / 2
        if self.experiment in ("ages", "profiles"):
            return c.fig2_duration_s
        return c.fig4_duration_s * 2 * (c.fig4_iterations_before + c.fig4_iterations_after + 2) * 1.5


def extra_methods() -> tuple[str, ...]:
    """Installed compensation methods beyond the paper's modes: the shipped baselines and any plugin.

    They join the leaderboard: Fig. 2, Fig. 3 and every map cell.
    """
    return tuple(m for m in installed_estimators() if m not in FIG2_MODES)


def fig4_reference_is_fig3(config: ExperimentConfig) -> bool:
    """Fig. 3's online run flies exactly Fig. 4's episodes at the post-switch delay.

    Same step scenario and seed, same episode length, as many iterations
    and the post-switch delay as Fig. 3's: so the learner "trained only at
    the post-switch delay" needs no run of its own.
    """
    return (config.fig3_iterations == config.fig4_iterations_before + config.fig4_iterations_after
            and config.fig3_duration_s == config.fig4_duration_s
            and config.downlink_mean_s == config.fig4_means_s[1])


def map_cells(config: ExperimentConfig) -> list[str]:
    """Every map cell name, ``<planner state>/<vehicles>/<downlink mean>``."""
    return [f"{ps}/{v}/{d:g}" for ps in PLANNER_STATES for v in MAP_VEHICLES for d in config.map_delays]
