"""The learner checkpoint: every UAV's method state in one ``.npz``.

Keys are ``uav<i>/<key>`` for the plain arrays of each method's
:meth:`~netuav_ground.estimators.Estimator.get_state`. The file is written
to a temporary name and renamed, so a crash mid-write leaves the previous
checkpoint whole.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["save_checkpoint", "restore_checkpoint"]


def save_checkpoint(path: str | Path, estimators: Sequence[Any]) -> None:
    """Write every estimator's state (``get_state()``) to ``path``, atomically."""
    arrays = {f"uav{q + 1}/{key}": np.asarray(value)
              for q, estimator in enumerate(estimators) for key, value in estimator.get_state().items()}
    tmp = Path(f"{path}.tmp.npz")
    np.savez(tmp, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as allow_pickle
    tmp.replace(path)


def restore_checkpoint(path: str | Path, estimators: Sequence[Any]) -> bool:
    """Restore the estimators from ``path`` if it exists; False if there is no file.

    Raises
    ------
    ValueError
        The file exists but is not a checkpoint these estimators can take
        (another mode, fleet size or a foreign file), naming what is allowed.
    """
    if not Path(path).is_file():
        return False
    try:
        with np.load(path, allow_pickle=False) as data:
            for q, estimator in enumerate(estimators):
                prefix = f"uav{q + 1}/"
                state = {k[len(prefix):]: data[k] for k in data.files if k.startswith(prefix)}
                if state:
                    estimator.set_state(state)
    except Exception as exc:  # noqa: BLE001 - a corrupt or foreign file, whatever numpy raises
        raise ValueError(f"learner.checkpoint {str(path)!r} cannot be restored ({type(exc).__name__}: {exc}); "
                         "allowed: an .npz this ground station wrote with the same compensation mode "
                         "and n_uav, or a path that does not exist yet") from exc
    return True
