"""Tests of the measured step response and ramp lag against closed forms.

Position loop per axis (profiles.py, controllers.py): commanded acceleration
kp e + kd (v_s - v) + (c / m) v_s, where v_s is the setpoint velocity (the
feed-forward; 0 without it) and the drag is -c v.  With ideal attitude this is
the second-order loop s^2 + (kd + c/m) s + kp, whose step response is
computed here in closed form; at a steady ramp of speed v the acceleration
equals c v / m, so the lag is (kd + c/m) v / kp without feed-forward and 0
with it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_vehicle.profiles import get_profile
from netuav_vehicle.step_response import ramp_lag, step_response

PROFILES = ["crazyflie_agile", "crazyflie_sluggish"]


def _second_order_step(kp: float, c: float) -> dict[str, float]:
    """Rise (10-90 %), overshoot and 5 % settling of s^2 + c s + kp (underdamped), unit step."""
    wn = math.sqrt(kp)
    z = c / (2.0 * wn)
    assert 0.0 < z < 1.0
    wd = wn * math.sqrt(1.0 - z * z)
    t = np.arange(0.0, 15.0, 1e-4)
    x = 1.0 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1.0 - z * z) * np.sin(wd * t))
    late = np.flatnonzero(np.abs(x - 1.0) > 0.05)[-1]
    return {"rise_time_s": float(t[np.argmax(x >= 0.9)] - t[np.argmax(x >= 0.1)]),
            "overshoot_m": math.exp(-math.pi * z / math.sqrt(1.0 - z * z)),
            "settling_time_s": float(t[late + 1])}


@pytest.mark.parametrize("name", PROFILES)
def test_step_response_matches_second_order(name: str) -> None:
    """Attitude and motor lags make the real loop a little faster-rising, not different in kind."""
    p = get_profile(name)
    measured = step_response(p)
    ideal = _second_order_step(p.pos_xy.kp, p.pos_xy.kd + p.drag_coefficient / p.mass)
    assert measured["rise_time_s"] == pytest.approx(ideal["rise_time_s"], rel=0.15)
    assert measured["settling_time_s"] == pytest.approx(ideal["settling_time_s"], rel=0.10)
    assert measured["overshoot_m"] == pytest.approx(ideal["overshoot_m"], abs=0.01)
    assert abs(measured["final_error_m"]) < 0.01


def test_sluggish_settles_slower_than_agile() -> None:
    agile, sluggish = (step_response(get_profile(n)) for n in PROFILES)
    assert sluggish["settling_time_s"] > 1.5 * agile["settling_time_s"]
    assert sluggish["rise_time_s"] > 1.5 * agile["rise_time_s"]


def test_step_response_scales_and_reports_unsettled() -> None:
    """A linear loop: a 0.5 m step has the same times; 1 s is too short to settle the sluggish one."""
    p = get_profile("crazyflie_agile")
    half, full = step_response(p, step_m=0.5), step_response(p)
    assert half["settling_time_s"] == pytest.approx(full["settling_time_s"], abs=0.02)
    assert step_response(get_profile("crazyflie_sluggish"), duration_s=1.0)["settling_time_s"] == math.inf
    with pytest.raises(ValueError, match="step_m"):
        step_response(p, step_m=0.0)


@pytest.mark.parametrize(("name", "closed_form"), [
    ("crazyflie_agile", (3.2 + 0.01 / 0.027) * 0.5 / 4.0),        # 0.4463 m
    ("crazyflie_sluggish", (1.1 + 0.02 / 0.0324) * 0.5 / 1.0),    # 0.8586 m
])
def test_ramp_lag_without_feedforward_is_kd_plus_drag_over_kp(name: str, closed_form: float) -> None:
    p = get_profile(name)
    assert closed_form == pytest.approx((p.pos_xy.kd + p.drag_coefficient / p.mass) * 0.5 / p.pos_xy.kp)
    assert ramp_lag(p, 0.5, velocity_feedforward=False) == pytest.approx(closed_form, rel=0.01)


@pytest.mark.parametrize("name", PROFILES)
def test_ramp_lag_with_feedforward_vanishes(name: str) -> None:
    assert abs(ramp_lag(get_profile(name), 0.5, velocity_feedforward=True)) < 1e-3
