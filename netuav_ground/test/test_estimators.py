"""The estimator registry and the fallback around a method: plugins that raise, return NaN or are misconfigured."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from netuav_ground.estimators import (
    BUILTIN_ESTIMATORS,
    Estimator,
    Observation,
    check_parameters,
    describe_estimators,
    estimator_factory,
    installed_estimators,
    register_estimator,
    unregister_estimator,
)
from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.parameters import default_ground_config, default_state_estimator, ground_config_from_parameters
from netuav_ground.planning_model import PlanningModel


class _Raising(Estimator):
    def estimate(self, obs: Observation) -> np.ndarray:
        raise RuntimeError("the plugin is broken")


class _Nan(Estimator):
    def estimate(self, obs: Observation) -> np.ndarray:
        return np.array([np.nan, 0.0])


class _WrongShape(Estimator):
    def estimate(self, obs: Observation) -> np.ndarray:
        return np.zeros(3)


class _Mutating(Estimator):
    def estimate(self, obs: Observation) -> np.ndarray:
        obs.y[0] = 99.0  # the station's own arrays are read-only
        return obs.y


class _Offset(Estimator):
    """``y + offset`` with one parameter, learning nothing but counting pairs; a checkpoint of its count."""

    learns = True

    @classmethod
    def validate_parameters(cls, params):
        offset = check_parameters(params, {"offset": 0.0})["offset"]
        if not isinstance(offset, float):
            raise ValueError(f"estimator.offset must be a float, got {offset!r}")
        return offset

    def __init__(self, config, context):
        super().__init__(config, context)
        self.count = 0

    def estimate(self, obs: Observation) -> np.ndarray:
        return obs.y + self.config

    def add_training_pair(self, pair) -> None:
        self.count += 1

    def episode_job(self):
        def job():
            raise np.linalg.LinAlgError("singular")
        return job

    def get_state(self):
        return {"count": np.array(self.count)}

    def set_state(self, state):
        self.count = int(state["count"])


class _BadValidator(Estimator):
    @classmethod
    def validate_parameters(cls, params):
        raise TypeError("cannot read that")

    def estimate(self, obs: Observation) -> np.ndarray:
        return obs.y


@pytest.fixture
def plugins():
    table = {"raising": _Raising, "nan": _Nan, "wrong_shape": _WrongShape, "mutating": _Mutating,
             "offset": _Offset, "bad_validator": _BadValidator}
    for name, factory in table.items():
        register_estimator(name, factory)
    yield table
    for name in table:
        unregister_estimator(name)


def _core(mode: str, **kw) -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2), compensation=mode, **kw))


def _run(core: GroundStationCore, steps: int) -> list:
    out = []
    for k in range(steps):
        t = 0.1 * k
        core.on_observation(0, t - 0.5, np.array([0.1 * k, 0.0]))
        core.on_observation(1, t - 0.5, np.array([1.0, -0.05 * k]))
        out.append(core.step(t))
    return out


def test_the_shipped_methods_come_first_and_are_found_by_name():
    assert installed_estimators()[:len(BUILTIN_ESTIMATORS)] == BUILTIN_ESTIMATORS
    assert [name for name, _ in describe_estimators()][:7] == list(BUILTIN_ESTIMATORS)
    for name in BUILTIN_ESTIMATORS:
        assert callable(estimator_factory(name).validate_parameters)
    with pytest.raises(ValueError, match="none, linear, batch, online, oracle, model_predictor, gp_residual"):
        estimator_factory("kalman")


def test_a_shipped_name_cannot_be_replaced():
    with pytest.raises(ValueError, match="shipped"):
        register_estimator("linear", _Raising)


@pytest.mark.parametrize("mode", ["raising", "nan", "wrong_shape", "mutating"])
def test_a_failing_plugin_falls_back_to_linear_compensation(plugins, mode, caplog):
    """Every step runs; the estimates are exactly those of ``linear`` on the same inputs; one warning."""
    core, linear = _core(mode), _core("linear")
    with caplog.at_level(logging.WARNING, logger="netuav_ground.compensation"):
        steps = _run(core, 8)
    reference = _run(linear, 8)
    for step, ref in zip(steps, reference, strict=True):
        np.testing.assert_array_equal(step.estimates, ref.estimates)
        assert np.isfinite(step.plans).all()
    assert core.estimator_fallbacks == 16  # 8 steps x 2 UAVs
    warnings = [r for r in caplog.records if mode in r.getMessage()]
    assert len(warnings) == 2  # once per UAV (throttled), not once per step
    np.testing.assert_array_equal(steps[-1].observations, reference[-1].observations)  # nothing was changed


def test_plugin_validates_its_own_keys(plugins):
    """Plugin parameters come from estimator keys and are validated by the plugin."""
    config, _ = ground_config_from_parameters({"n_uav": 2, "compensation": "offset", "estimator.offset": 0.25})
    assert config.estimator_params == {"offset": 0.25}
    steps = _run(GroundStationCore(config), 2)
    np.testing.assert_allclose(steps[-1].estimates, [[0.1 + 0.25, 0.25], [1.25, -0.05 + 0.25]])
    with pytest.raises(ValueError, match=r"compensation 'offset'.*estimator\.offset must be a float"):
        ground_config_from_parameters({"compensation": "offset", "estimator.offset": "far"})
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) estimator\.ofset; allowed: estimator\.offset"):
        ground_config_from_parameters({"compensation": "offset", "estimator.ofset": 1.0})
    with pytest.raises(ValueError, match=r"compensation 'bad_validator': invalid parameters: cannot read that"):
        default_ground_config(compensation="bad_validator")


def test_shipped_method_refuses_estimator_keys():
    """A shipped method without parameters refuses estimator keys."""
    with pytest.raises(ValueError, match=r"compensation 'linear'.*estimator\.gain.*allowed: none"):
        ground_config_from_parameters({"compensation": "linear", "estimator.gain": 1.0})


def test_failing_training_is_counted(plugins):
    """A failing training job is counted and the station goes on."""
    est = default_state_estimator("offset", PlanningModel(), offset=0.0)
    est.add_training_pair(np.zeros(2), np.zeros(2), np.ones(2))
    assert est.method.count == 1 and est.uses_learner
    est.end_episode()  # the job raises LinAlgError inside: counted, nothing installed
    assert est.training_errors == 1
    np.testing.assert_array_equal(est.estimate(np.ones(2), np.zeros(2)), np.ones(2))


def test_plugin_state_round_trips_through_a_checkpoint(plugins, tmp_path):
    est = default_state_estimator("offset", PlanningModel())
    for _ in range(3):
        est.add_training_pair(np.zeros(2), np.zeros(2), np.ones(2))
    np.savez(tmp_path / "c.npz", **est.get_state())
    restored = default_state_estimator("offset", PlanningModel())
    with np.load(tmp_path / "c.npz") as data:
        restored.set_state(dict(data))
    assert restored.method.count == 3
    with pytest.raises(ValueError, match="does not match"):
        default_state_estimator("linear", PlanningModel()).set_state(est.get_state())


class _Counting(Estimator):
    """Counts its validations (class-wide) and keeps the config it was built with."""

    validations = 0

    @classmethod
    def validate_parameters(cls, params):
        cls.validations += 1
        return {"seen": dict(params)}

    def estimate(self, obs: Observation) -> np.ndarray:
        return obs.y + obs.gamma


def test_a_configuration_is_validated_once_for_the_whole_fleet():
    """Building the configuration validates the method's keys; the N estimators take that config as it is."""
    register_estimator("counting", _Counting)
    try:
        _Counting.validations = 0
        config, _ = ground_config_from_parameters({"n_uav": 3, "initial_positions": [0.0] * 6,
                                                   "compensation": "counting", "estimator.k": 1})
        core = GroundStationCore(config)
        for k in range(2):
            core.step(0.1 * k)
        assert _Counting.validations == 1
        assert [e.method.config for e in core.estimators] == [{"seen": {"k": 1}}] * 3
        assert all(e.method.config is config.estimator_config for e in core.estimators)
    finally:
        unregister_estimator("counting")


def test_declared_parameters_are_filled_and_checked_by_type_and_range():
    from netuav_ground.estimator_api import EstimatorParameter, check_declared

    declared = {"weight": EstimatorParameter(1.0, "w", 0.0, 5.0, lo_open=True),
                "count": EstimatorParameter(3, "n", 1),
                "on": EstimatorParameter(True, "b"),
                "kind": EstimatorParameter("a", "k", choices=("a", "b"))}
    assert check_declared({}, declared) == {"weight": 1.0, "count": 3, "on": True, "kind": "a"}
    assert check_declared({"weight": 5, "count": 1, "on": False, "kind": "b"}, declared) == \
        {"weight": 5.0, "count": 1, "on": False, "kind": "b"}
    for params, message in (({"weight": 0.0}, r"estimator\.weight must be a number > 0 and <= 5, got 0\.0"),
                            ({"weight": 5.5}, r"estimator\.weight must be a number > 0 and <= 5"),
                            ({"weight": True}, r"estimator\.weight must be a number, got True"),
                            ({"count": 0}, r"estimator\.count must be an integer >= 1, got 0"),
                            ({"count": 2.0}, r"estimator\.count must be an integer >= 1"),
                            ({"on": 1}, r"estimator\.on must be true or false"),
                            ({"kind": "c"}, r"estimator\.kind must be one of a, b, got 'c'"),
                            ({"knd": "a"}, r"unknown parameter\(s\) estimator\.knd; allowed: estimator\.count")):
        with pytest.raises(ValueError, match=message):
            check_declared(params, declared)
