"""EpisodeTrainer: per-episode training in a thread equals training in line; the checkpoint follows."""

from __future__ import annotations

import time

import numpy as np

from netuav_ground.episode_training import EpisodeTrainer
from netuav_ground.ground_core import GroundStationCore
from netuav_ground.mpc import MPCConfig
from netuav_ground.parameters import default_ground_config


def _core() -> GroundStationCore:
    return GroundStationCore(default_ground_config(mpc=MPCConfig(n_uav=1), compensation="batch"))


def _feed(core: GroundStationCore, steps: int) -> None:
    for k in range(steps):
        if k >= 3:
            core.on_observation(0, (k - 3) * 0.1, np.array([0.02 * (k - 3), 0.0]))
        core.step(k * 0.1)


def test_threaded_update_equals_inline(tmp_path):
    """Episode update in a thread matches the inline one and saves."""
    inline, threaded = _core(), _core()
    _feed(inline, 60)
    _feed(threaded, 60)
    inline.end_episode()
    errors: list[str] = []
    checkpoint = tmp_path / "learner.npz"
    trainer = EpisodeTrainer(threaded, episode_length_s=2.0, start_s=0.0, checkpoint=str(checkpoint),
                             on_error=errors.append)
    assert not trainer.poll(1.9)  # not due yet: nothing started
    trainer.poll(2.0)  # due: the job starts in the worker thread
    deadline = time.monotonic() + 30.0
    while not trainer.poll(2.1) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert trainer.installed == 1 and errors == []
    assert threaded.learner_samples == inline.learner_samples > 0
    probe = np.array([0.5, 0.0])
    np.testing.assert_allclose(threaded.estimators[0].estimate(probe, np.zeros(2)),
                               inline.estimators[0].estimate(probe, np.zeros(2)), atol=1e-12)
    assert checkpoint.is_file()
    trainer.finish()


def test_waiting_trainer_installs_in_the_poll_that_started_it():
    """Lockstep: the update started by a poll is installed by that poll (the tick decides, not the machine)."""
    inline, waited = _core(), _core()
    _feed(inline, 60)
    _feed(waited, 60)
    inline.end_episode()
    trainer = EpisodeTrainer(waited, episode_length_s=2.0, start_s=0.0, checkpoint="", on_error=print, wait=True)
    assert not trainer.poll(1.9)
    assert trainer.poll(2.0) and trainer.installed == 1
    assert waited.learner_samples == inline.learner_samples > 0
    trainer.finish()


def test_unwritable_checkpoint_is_reported(tmp_path):
    """A checkpoint that cannot be written is reported not raised."""
    core = _core()
    _feed(core, 40)
    errors: list[str] = []
    trainer = EpisodeTrainer(core, 1.0, 0.0, str(tmp_path / "no_such_dir" / "learner.npz"), errors.append)
    trainer.poll(1.0)
    trainer.finish()  # installs the update in flight, then fails to save: reported, station goes on
    assert core.learner_samples > 0
    assert any("checkpoint" in e for e in errors)
