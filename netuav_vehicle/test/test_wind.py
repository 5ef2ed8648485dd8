"""Tests of the wind model: configuration, OU statistics, seeding.

Oracle for the gust: an exactly discretised OU process with standard
deviation sigma and time constant tau is stationary with mean 0, standard
deviation sigma and lag-dt autocorrelation exp(-dt / tau).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from netuav_vehicle.wind import WindConfig, WindModel

DT = 0.1


def _series(model: WindModel, n: int, dt: float = DT) -> np.ndarray:
    return np.array([model.velocity(k * dt) for k in range(n)])


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"mean_xy": (1.0, math.nan)}, "wind.mean"),
    ({"mean_xy": (1.0,)}, "wind.mean"),
    ({"mean_xy": "ab"}, "wind.mean"),
    ({"gust_std": -0.1}, "wind.gust_std"),
    ({"gust_std": math.inf}, "wind.gust_std"),
    ({"gust_std": True}, "wind.gust_std"),
    ({"gust_time_constant": 0.0}, "wind.gust_time_constant"),
    ({"gust_time_constant": -1.0}, "wind.gust_time_constant"),
])
def test_invalid_config_names_the_parameter(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        WindConfig(**kwargs)  # type: ignore[arg-type]


def test_enabled_only_with_mean_or_gusts() -> None:
    assert not WindConfig().enabled
    assert not WindConfig(mean_xy=(0.0, 0.0), gust_std=0.0, gust_time_constant=5.0).enabled
    assert WindConfig(mean_xy=(0.0, -0.5)).enabled
    assert WindConfig(gust_std=0.3).enabled


def test_invalid_seed_entropy_is_refused() -> None:
    for entropy in ([], [-1], [1.5], [True]):
        with pytest.raises(ValueError, match="seed_entropy"):
            WindModel(WindConfig(gust_std=1.0), entropy)  # type: ignore[arg-type]


def test_still_air_and_constant_wind_draw_nothing() -> None:
    """Without gusts the wind is the mean exactly, and the generator is never touched."""
    for mean in ((0.0, 0.0), (1.5, -0.25)):
        model = WindModel(WindConfig(mean_xy=mean), [7, 1])
        before = model._rng.bit_generator.state
        assert {model.velocity(k * DT) for k in range(50)} == {mean}
        assert model._rng.bit_generator.state == before


def test_gust_statistics_match_the_configured_process() -> None:
    """Mean, std and lag-1 autocorrelation of a long run, per axis, against the closed forms."""
    sigma, tau, mean = 0.8, 2.0, (1.0, -0.5)
    w = _series(WindModel(WindConfig(mean_xy=mean, gust_std=sigma, gust_time_constant=tau), [3, 2]), 100_000)
    a = math.exp(-DT / tau)
    # About n (1 - a) / (1 + a) = 2,500 independent samples: the mean's standard error is 0.016 m/s.
    for axis in range(2):
        g = w[:, axis] - mean[axis]
        assert g.mean() == pytest.approx(0.0, abs=0.07)
        assert g.std() == pytest.approx(sigma, rel=0.06)
        rho = np.corrcoef(g[:-1], g[1:])[0, 1]
        assert rho == pytest.approx(a, abs=0.005)
    assert abs(np.corrcoef(w[:, 0], w[:, 1])[0, 1]) < 0.06  # independent axes


def test_start_is_stationary() -> None:
    """The first sample over many seeds already has the stationary spread sigma."""
    sigma = 0.5
    first = np.array([WindModel(WindConfig(gust_std=sigma), [s])
                      .velocity(0.0) for s in range(4000)])
    assert first.std(axis=0) == pytest.approx([sigma, sigma], rel=0.06)
    assert np.abs(first.mean(axis=0)).max() < 0.04


def test_variable_step_uses_the_exact_discretisation() -> None:
    """Steps of 0.3 s correlate as exp(-0.3 / tau), not as exp(-0.1 / tau)."""
    tau = 1.0
    w = _series(WindModel(WindConfig(gust_std=1.0, gust_time_constant=tau), [9]), 60_000, dt=0.3)[:, 0]
    assert np.corrcoef(w[:-1], w[1:])[0, 1] == pytest.approx(math.exp(-0.3 / tau), abs=0.01)


def test_same_seed_same_wind_different_seed_different() -> None:
    cfg = WindConfig(mean_xy=(0.2, 0.0), gust_std=0.4, gust_time_constant=1.5)
    a, b, c = (_series(WindModel(cfg, e), 200) for e in ([5, 1], [5, 1], [5, 2]))
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_same_time_repeats_and_time_may_not_go_back() -> None:
    model = WindModel(WindConfig(gust_std=1.0), [1])
    model.velocity(0.0)
    w = model.velocity(0.1)
    assert model.velocity(0.1) == w
    with pytest.raises(ValueError, match="go back"):
        model.velocity(0.05)
    with pytest.raises(ValueError, match="finite"):
        model.velocity(math.nan)
