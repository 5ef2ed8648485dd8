"""GroundStationCore when ROS time jumps (a looping player under use_sim_time)."""

from __future__ import annotations

import numpy as np

from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.parameters import default_ground_config

T = 0.1


def _run(core: GroundStationCore, t0: float, steps: int) -> list:
    out = []
    for k in range(steps):
        t = t0 + k * T
        for q in range(2):
            core.on_observation(q, t - 0.3, np.array([0.1 * k, -0.1 * k]))
        out.append(core.step(t))
    return out


def test_backward_jump_resets_and_resumes() -> None:
    """Backward jump resets observations and pending pairs and resumes."""
    core = GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                          compensation="online"))
    steps = _run(core, 1000.0, 30)
    assert all(s is not None for s in steps[1:])
    assert sum(len(c) for c in core.collectors) > 0  # training pairs waiting for their later observation
    learned = core.learner_samples
    assert "reset" in core.on_clock_jump(-900.0)
    assert not core.ready()
    assert sum(len(c) for c in core.collectors) == 0  # pairs from the old timeline would pair wrongly
    assert core.step(100.0) is None  # nothing observed on the new timeline yet: no plan from old stamps
    # Within one control period of the first observations on the new timeline: planning again, all active.
    after = _run(core, 100.0, 5)
    assert after[0] is not None and after[0].active.all()
    for s in after:
        assert np.all(np.isfinite(s.plans)) and np.all(np.isfinite(s.estimates))
        assert np.all(s.observation_age_s < 1.0)
    assert core.learner_samples >= learned  # what was learned is kept


def test_forward_jump_is_a_gap_not_own_lateness() -> None:
    core = GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                          compensation="linear", stale_timeout_s=1.5))
    _run(core, 1000.0, 10)
    assert core.on_clock_jump(5.0) == "treated as a gap"
    step = core.step(1000.9 + 5.0)  # no observation for 5 s: both stale, as after a downlink gap
    assert step is not None and not step.active.any()
    # Without the reset the jump would count as the station's own lateness and keep them active.
    other = GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=2, horizon=10, control_horizon=10),
                                           compensation="linear", stale_timeout_s=1.5))
    _run(other, 1000.0, 10)
    late = other.step(1000.9 + 5.0)
    assert late is not None and late.active.all()
