"""The lockstep tick grid, against the simulator's own arithmetic (``np.arange(ticks) * period``)."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_common.lockstep import period_ns, tick_ns, tick_seconds, tick_time


@pytest.mark.parametrize("period", [0.1, 0.05, 0.02, 1 / 3])
def test_a_stamp_comes_back_as_the_simulators_tick_time(period: float) -> None:
    # The simulator's times: np.arange(ticks) * period (netuav_sim.simulator.Simulator.run_episode).
    times = np.arange(2000) * period
    for k in range(2000):
        assert tick_time(k, period) == times[k]
        assert tick_seconds(tick_ns(k, period), period) == times[k]  # bit for bit, not approximately


def test_a_stamp_off_the_grid_is_refused() -> None:
    assert period_ns(0.1) == 100_000_000
    with pytest.raises(ValueError, match="not a tick"):
        tick_seconds(150_000_000, 0.1)
    with pytest.raises(ValueError, match="at least 1 ns"):
        period_ns(1e-12)
