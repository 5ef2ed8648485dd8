"""The paper's setup (Sec. VI) as scenarios built in code: Gaussian delays, the step and waypoint tasks, ns-3 cells."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from netuav_ground.estimators import estimator_parameters
from netuav_sim.scenario import Scenario

from .config import LEARNING_MODES, PROFILES, STEP_START, STEP_TARGET, WAYPOINT_POINTS, WAYPOINT_TIMES, ExperimentConfig

__all__ = ["gaussian_delay", "base_scenario", "ns3_scenario"]


def gaussian_delay(prefix: str, mean: float, variance: float) -> dict[str, Any]:
    """Flat relay keys of a N(mean, variance) delay; mean 0 is a constant zero.

    A zero-mean Gaussian delay would be truncated at 0 and so have a
    positive mean (0.36 s for variance 0.2), which is not "no delay".
    """
    if mean == 0.0:
        return {f"{prefix}.delay.type": "constant", f"{prefix}.delay.value": 0.0}
    return {f"{prefix}.delay.type": "gaussian", f"{prefix}.delay.mean": float(mean),
            f"{prefix}.delay.variance": float(variance)}


def base_scenario(seed: int, reference: str = "step", compensation: str = "linear",
                  config: ExperimentConfig | None = None, profiles: Sequence[str] = PROFILES,
                  features: str = "paper", standardize: bool = False) -> Scenario:
    """The paper's setup (Sec. VI) as a scenario, like ``config/step.yaml``.

    Parameters
    ----------
    seed : int
        The scenario seed (link and wind randomness).
    reference : {"step", "waypoints"}
    compensation : str
        Ground station compensation mode.
    config : ExperimentConfig, optional
        Learner settings, vehicles, wind and delays.
    profiles : sequence of str
        Vehicle profile of each UAV (default: the two shipped profiles).
    features, standardize : str, bool
        The learner's feature set and standardisation (``batch`` and ``online`` only, like the
        configuration's learner settings).
    """
    cfg = config or ExperimentConfig()
    ground: dict[str, Any] = {
        "compensation": compensation, "mpc.horizon": 20, "mpc.control_horizon": 20, "mpc.q_weight": 2.0,
        "mpc.r_weight": 10.0, "mpc.state_bound": 10.0, "mpc.input_bound": 1.0, "planner_state": cfg.planner_state}
    if compensation in LEARNING_MODES:  # the LS-SVR's settings, as far as the method owns them (online: all)
        learner = {"c": cfg.learner_c, "length_scale": cfg.learner_length_scale, "budget": cfg.budget,
                   "train_every_step": cfg.train_every_step, "features": features, "standardize": standardize}
        owned = estimator_parameters(compensation)
        ground.update({f"estimator.{k}": v for k, v in learner.items() if k in owned})
    if reference == "step":
        ground.update({"reference.type": "step", "reference.target": list(STEP_TARGET)})
    elif reference == "waypoints":
        ground.update({"reference.type": "waypoints", "reference.times": list(WAYPOINT_TIMES),
                       "reference.points": list(WAYPOINT_POINTS)})
    else:
        raise ValueError(f"reference must be step or waypoints, got {reference!r}")
    relay = {**gaussian_delay("uplink", cfg.uplink_mean_s, cfg.delay_variance),
             **gaussian_delay("downlink", cfg.downlink_mean_s, cfg.delay_variance),
             "uplink.order": cfg.link_order, "downlink.order": cfg.link_order}
    return Scenario(
        shared={"n_uav": 2, "control_period": 0.1, "planning_gain": 0.05, "seed": int(seed),
                "initial_positions": [STEP_START[0], STEP_START[1], STEP_START[0], STEP_START[1]]},
        ground=ground,
        vehicle={"profiles": list(profiles), "altitude": 1.0, "tracking": cfg.tracking,
                 "wind.mean": list(cfg.wind_mean_xy), "wind.gust_std": cfg.wind_gust_std},
        relay=relay, simulation={"duration": 60.0, "episodes": 1})


def ns3_scenario(seed: int, mode: str, cell: str, config: ExperimentConfig) -> Scenario:
    """The map's waypoint scenario for an ns-3 cell ``<distance m>/<UAVs>`` (or ``gaussian/<UAVs>``).

    The vehicles alternate the two profiles, as in Fig. 2; the UAVs start on
    a 0.5 m grid at the origin and the ground station's antenna is at
    (-distance, 0, 1.5), so the waypoints take them up to 4 m further away.
    """
    where, fleet = cell.split("/")
    n = int(fleet)
    positions = [float(v) for i in range(n) for v in (i % 5 * 0.5, i // 5 * 0.5)]
    scenario = base_scenario(seed, "waypoints", mode, config).with_overrides(
        shared={"n_uav": n, "initial_positions": positions})
    if where != "gaussian":  # ns-3 decides delays, losses and order: the link takes no other keys
        scenario.relay.clear()
        scenario.relay.update({"uplink.delay.type": "ns3", "downlink.delay.type": "ns3",
                               "ns3.ground_position": [-float(where), 0.0, 1.5]})
    return scenario
