"""A vehicle's configuration from flat ROS-style parameters.

Shared by the vehicle node and the in-process simulator. Keys:

===========================  ======================================================
``uav_id``                   this UAV's id, 1-based (node namespace /uav<id>)
``n_uav``                    fleet size (only checked against uav_id)
``seed``                     random seed, >= 0; the node's wind is seeded [seed, uav_id]
``control_period``           1/f_l, s (default 0.1)
``planning_gain``            v: the setpoint moves v * u per control period
``profiles``                 profile names; UAV i takes profiles[(i-1) % len]
``profile``                  this UAV's profile, overriding ``profiles``
``initial_positions``        flat [x1, y1, x2, y2, ...] per UAV, m (default 0)
``altitude``                 flight altitude, m (default 1)
``physics_hz``               physics rate, Hz (default 240)
``expected_length``          Nu a ControlSequence must have (0: any length)
``tracking``                 how planned inputs become the tracked reference:
                             ``smoothed`` (default: the profile's jerk-limited
                             smoother, tracked with feed-forward) or ``mismatched``
                             (the planning model's setpoint as a fixed position)
``wind.mean``                constant wind [wx, wy], m/s (default [0, 0])
``wind.gust_std``            gust standard deviation per axis, m/s (default 0)
``wind.gust_time_constant``  gust correlation time, s (default 2)
===========================  ======================================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from netuav_common.errors import ConfigError, config_errors
from netuav_common.param_specs import ParamSpec, defaults_of
from netuav_common.typed_params import as_float, as_int, as_list, as_str, as_xy_pairs, with_defaults

from .profiles import QuadrotorParams, get_profile
from .vehicle_core import TRACKING_MODES
from .wind import WindConfig

__all__ = ["VEHICLE_DEFAULTS", "VEHICLE_PARAMETERS", "VehicleConfig", "vehicle_config_from_parameters"]

#: Every vehicle parameter: default, description, range; only planning_gain changes live.
VEHICLE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("uav_id", 1, "this UAV's id, 1-based; checked against the node's namespace (.../uav<id>)", 1),
    ParamSpec("n_uav", 2, "fleet size (only checked against uav_id)", 1),
    ParamSpec("seed", 0, "random seed; the wind is seeded [seed, uav_id]", 0),
    ParamSpec("control_period", 0.1, "1/f_l: control period, s", 1e-3, 10.0),
    ParamSpec("planning_gain", 0.05, "v: the setpoint moves v * u per control period, m", 1e-6, 10.0, live=True),
    ParamSpec("profiles", ["crazyflie_agile", "crazyflie_sluggish"],
              "quadrotor profile names; UAV i takes profiles[(i-1) % len]"),
    ParamSpec("profile", "", "this UAV's profile, overriding profiles ('': use profiles)"),
    ParamSpec("initial_positions", [0.0, 0.0], "flat [x1, y1, x2, y2, ...] start positions per UAV, m (world frame)"),
    ParamSpec("altitude", 1.0, "flight altitude, m", 0.05, 100.0),
    ParamSpec("physics_hz", 240, "pybullet physics rate, Hz", 10, 10000),
    ParamSpec("expected_length", 0, "Nu a ControlSequence must have (0: any length)", 0),
    ParamSpec("tracking", "smoothed", "how planned inputs become the tracked reference: smoothed (jerk-limited "
              "smoother and feed-forward) or mismatched (the planning model's setpoint as a fixed position)"),
    ParamSpec("wind.mean", [0.0, 0.0], "constant wind [wx, wy], m/s"),
    ParamSpec("wind.gust_std", 0.0, "gust standard deviation per axis, m/s", 0.0, 50.0),
    ParamSpec("wind.gust_time_constant", 2.0, "gust correlation time, s", 1e-3),
)
VEHICLE_DEFAULTS: dict[str, Any] = defaults_of(VEHICLE_PARAMETERS)


@dataclass(frozen=True)
class VehicleConfig:
    """One UAV's configuration."""

    uav_id: int
    params: QuadrotorParams
    initial_position: tuple[float, float, float]
    control_period: float
    planning_gain: float
    altitude: float
    physics_hz: int
    expected_length: int | None
    seed: int = 0
    tracking: str = "smoothed"
    wind: WindConfig = WindConfig()


def vehicle_config_from_parameters(params: Mapping[str, Any]) -> VehicleConfig:
    """Validate flat parameters (defaults filled in) and build one UAV's configuration.

    Raises
    ------
    ConfigError
        For an unknown parameter name or a value out of range, naming it.
    """
    p = with_defaults(params, VEHICLE_DEFAULTS)
    uav_id, n_uav = as_int(p, "uav_id"), as_int(p, "n_uav")
    if uav_id < 1:
        raise ConfigError(f"uav_id must be >= 1, got {uav_id}")
    if uav_id > n_uav:
        raise ConfigError(f"uav_id must be in 1..n_uav={n_uav}, got {uav_id}")
    for key in ("control_period", "planning_gain", "altitude"):
        if not as_float(p, key) > 0:
            raise ConfigError(f"{key} must be a finite number > 0, got {p[key]!r}")
    if as_int(p, "physics_hz") < 10:
        raise ConfigError(f"physics_hz must be >= 10, got {p['physics_hz']}")
    profiles = as_list(p, "profiles")
    name = as_str(p, "profile") or (profiles[(uav_id - 1) % len(profiles)] if profiles else "")
    if not name:
        raise ConfigError("profiles must name at least one profile (or set profile)")
    xy = as_xy_pairs(p, "initial_positions", uav_id)[uav_id - 1]
    expected = as_int(p, "expected_length")
    if expected < 0:
        raise ConfigError(f"expected_length must be >= 0 (0: any), got {expected}")
    tracking = as_str(p, "tracking")
    if tracking not in TRACKING_MODES:
        raise ConfigError(f"tracking must be one of {', '.join(TRACKING_MODES)}, got {tracking!r}")
    seed = as_int(p, "seed")
    if seed < 0:
        raise ConfigError(f"seed must be >= 0, got {seed}")
    mean = as_list(p, "wind.mean")
    if len(mean) != 2:
        raise ConfigError(f"wind.mean must be [wx, wy] m/s, got {mean!r}")
    with config_errors():  # the profile and the wind check their own values
        profile = get_profile(name)
        wind = WindConfig(mean_xy=(as_float({"wind.mean": mean[0]}, "wind.mean"),
                                   as_float({"wind.mean": mean[1]}, "wind.mean")),
                          gust_std=as_float(p, "wind.gust_std"),
                          gust_time_constant=as_float(p, "wind.gust_time_constant"))
    return VehicleConfig(
        uav_id=uav_id, params=profile, initial_position=(xy[0], xy[1], as_float(p, "altitude")),
        control_period=as_float(p, "control_period"), planning_gain=as_float(p, "planning_gain"),
        altitude=as_float(p, "altitude"), physics_hz=as_int(p, "physics_hz"), expected_length=expected or None,
        seed=seed, tracking=tracking, wind=wind)
