"""Per-episode learner updates of a live ground station, off the control thread.

Every ``episode_length_s`` of station time the core's
:meth:`~netuav_ground.ground_core.GroundStationCore.episode_job` is started
in one worker thread, and control steps go on with the current learners
meanwhile (training at the budget takes about 0.4 s per UAV); the next poll
after it finishes installs it and saves the checkpoint. A method that learns
pair by pair has no job: its checkpoint is saved at the episode's end.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait

import numpy as np

from .checkpoint import save_checkpoint
from .ground_core import GroundStationCore

__all__ = ["EpisodeTrainer"]

_log = logging.getLogger(__name__)


class EpisodeTrainer:
    """Starts, installs and checkpoints the episode's training; the caller holds the core's lock.

    Parameters
    ----------
    core : GroundStationCore
    episode_length_s : float
        Station time between updates, s (0: never).
    start_s : float
        Station time the first episode starts at, s.
    checkpoint : str
        ``.npz`` saved after each update ("": none).
    on_error : callable
        ``on_error(text)`` for a failed update or checkpoint (the station goes on).
    """

    def __init__(self, core: GroundStationCore, episode_length_s: float, start_s: float, checkpoint: str,
                 on_error: Callable[[str], object], wait: bool = False) -> None:
        self.core = core
        self.wait = wait
        self.episode_length_s = episode_length_s
        self.checkpoint = checkpoint
        self._on_error = on_error
        self._next_s = start_s + episode_length_s
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="learner")
        self._running: Future | None = None
        self.installed = 0  # episode updates installed

    def save(self) -> None:
        """Write the learners to the checkpoint (if one is set); OSError if it cannot."""
        if self.checkpoint:
            save_checkpoint(self.checkpoint, self.core.estimators)

    def shift(self, delta_s: float) -> None:
        """Station time jumped by ``delta_s``: the next update is due as long after the jump as it was before."""
        self._next_s += delta_s

    def poll(self, now_s: float) -> bool:
        """Install a finished update, start the next one when due; True if an update was installed.

        With ``wait`` (lockstep) an update started here is waited for and installed in the same call,
        so the step it follows decides when it takes effect, not the machine's speed.
        """
        installed = self._install_finished()
        if self.episode_length_s > 0 and now_s >= self._next_s:
            self._next_s += self.episode_length_s
            if self._running is None and (job := self.core.episode_job()) is not None:
                self._running = self._pool.submit(job)
                if self.wait:
                    futures_wait([self._running])
                    installed = self._install_finished() or installed
            elif self._running is None and self.core.learner_samples:  # learning pair by pair: no job
                try:
                    self.save()
                except OSError as exc:
                    self._on_error(f"learner checkpoint failed: {exc}")
        return installed

    def _install_finished(self) -> bool:
        if self._running is None or not self._running.done():
            return False
        future, self._running = self._running, None
        installed = False
        try:
            self.core.install_episode(future.result())
            installed = True
            self.installed += 1
            self.save()
        except (ValueError, OSError, np.linalg.LinAlgError) as exc:
            self._on_error(f"learner update / checkpoint failed: {exc}")
        return installed

    def finish(self, timeout_s: float = 60.0) -> None:
        """At shutdown: wait for an update in flight, install it, end the thread, save the checkpoint."""
        if self._running is not None:
            try:
                self.core.install_episode(self._running.result(timeout=timeout_s))
            except Exception as exc:  # noqa: BLE001 - shutting down; the checkpoint keeps the last good state
                self._on_error(f"last learner update lost: {exc}")
            self._running = None
        self._pool.shutdown(wait=True, cancel_futures=True)
        try:
            self.save()
        except OSError as exc:
            self._on_error(f"could not save learner.checkpoint: {exc}")
