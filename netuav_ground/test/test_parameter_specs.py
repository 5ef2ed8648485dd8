"""The ground station's declared parameters: which are live, and the method's own keys."""

from __future__ import annotations

from netuav_ground.parameters import GROUND_DEFAULTS, GROUND_PARAMETERS, ground_extra_parameter


def test_every_default_is_declared_and_the_live_ones_are_listed():
    assert [s.name for s in GROUND_PARAMETERS] == list(GROUND_DEFAULTS)
    assert {s.name for s in GROUND_PARAMETERS if s.live} == {
        "mpc.q_weight", "mpc.r_weight", "mpc.state_bound", "mpc.input_bound", "mpc.increment_bound", "stale_timeout",
        "compensation"}
    assert all(s.description for s in GROUND_PARAMETERS)


def test_a_methods_own_keys_are_declared_as_given_and_live():
    spec = ground_extra_parameter("estimator.kernel_scale", 2.0)
    assert spec is not None and spec.default == 2.0 and spec.live and spec.kind == "double"
    assert ground_extra_parameter("mpc.q_weigth", 2.0) is None  # a misspelling stays unknown
