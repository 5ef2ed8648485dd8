"""The learner checkpoint: a restored online learner predicts as the saved one; foreign files are refused."""

from __future__ import annotations

import numpy as np
import pytest

from netuav_ground.checkpoint import restore_checkpoint, save_checkpoint
from netuav_ground.compensation import StateEstimator
from netuav_ground.parameters import default_state_estimator
from netuav_ground.planning_model import PlanningModel


def _trained(seed: int) -> list[StateEstimator]:
    rng = np.random.default_rng(seed)
    estimators = [default_state_estimator("online", PlanningModel(), budget=40, uav_index=q) for q in range(2)]
    for estimator in estimators:
        for _ in range(60):
            y, gamma = rng.normal(size=2), rng.normal(size=2) * 0.1
            estimator.add_training_pair(y, gamma, y + gamma + 0.05 * np.sin(y))
        estimator.train_pending()
    return estimators


def test_saved_learners_come_back_equal(tmp_path):
    path = tmp_path / "learner.npz"
    saved = _trained(1)
    save_checkpoint(path, saved)
    assert not list(tmp_path.glob("*.tmp.npz"))  # written under a temporary name, then renamed
    restored = [default_state_estimator("online", PlanningModel(), budget=40, uav_index=q) for q in range(2)]
    assert restore_checkpoint(path, restored)
    probe = np.array([0.3, -0.2])
    for a, b in zip(saved, restored):
        assert b.sample_count == a.sample_count == 40
        np.testing.assert_allclose(b.estimate(probe, np.zeros(2)), a.estimate(probe, np.zeros(2)), rtol=0, atol=1e-12)


def test_missing_and_foreign_checkpoints(tmp_path):
    """Missing file is no checkpoint and a foreign file is an error."""
    estimators = [default_state_estimator("online", PlanningModel(), budget=40)]
    assert not restore_checkpoint(tmp_path / "absent.npz", estimators)
    foreign = tmp_path / "foreign.npz"
    foreign.write_text("not an npz file\n")
    with pytest.raises(ValueError, match="cannot be restored.*allowed"):
        restore_checkpoint(foreign, estimators)
