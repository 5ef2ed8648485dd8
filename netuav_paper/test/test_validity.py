"""Check (b) of the instrument on hand-made summaries: when a method beats the oracle, and what it says why."""

from __future__ import annotations

from netuav_paper.config import ExperimentConfig
from netuav_paper.validity import validity_checks

CONFIG = ExperimentConfig.quick(2)


def _summary(mean: float, ci: tuple[float, float], **leads: float) -> dict:
    out = {"fig2.mode_minus_oracle_m.velocity_extrapolation": {"mean": mean, "n": 3, "ci95": list(ci)}}
    for name, value in leads.items():
        out[f"fig2.{name}.velocity_extrapolation"] = {"mean": value, "n": 3}
    return out


def _check_b(summary: dict):
    (check,) = [c for c in validity_checks([], summary, CONFIG) if c.check == "b"]
    return check


def test_a_method_whose_interval_reaches_zero_does_not_beat_the_oracle():
    check = _check_b(_summary(-0.001, (-0.003, 0.0005)))
    assert check.passed is True and "beaten" not in check.detail


def test_beating_the_oracle_while_leading_it_as_the_uavs_decelerate_names_that_cause():
    check = _check_b(_summary(-0.002, (-0.004, -0.0004), estimate_lead_m=-0.0068,
                              estimate_lead_decelerating_m=0.014))
    assert check.passed is False
    assert "trails the true planner state along the motion by 0.0068 m" in check.detail
    assert "leads it by 0.0140 m while the UAVs decelerate" in check.detail and "brakes early" in check.detail


def test_beating_the_oracle_without_a_lead_says_the_cause_is_not_identified():
    check = _check_b(_summary(-0.002, (-0.004, -0.0004), estimate_lead_m=-0.0068,
                              estimate_lead_decelerating_m=-0.001))
    assert check.passed is False and "not identified" in check.detail
    assert "not identified" in _check_b(_summary(-0.002, (-0.004, -0.0004))).detail
