"""The learner checkpoint: every UAV's method state in one ``.npz``.

Keys are ``uav<i>/<key>`` for the plain arrays of each method's
:meth:`~netuav_ground.estimators.Estimator.get_state`. The file is written
to a temporary name and renamed, so a crash mid-write leaves the previous
checkpoint whole.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from netuav_common.errors import CheckpointError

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
    CheckpointError
        The file exists but is not a checkpoint these estimators can take
        (another mode, fleet size or a foreign file), naming what is allowed.
        An array whose header claims more than its member holds is refused
        before it is allocated (:func:`_check_members`).
    """
    if not Path(path).is_file():
        return False
    allowed = ("allowed: an .npz this ground station wrote with the same compensation mode "
               "and n_uav, or a path that does not exist yet")
    try:
        _check_members(path)
        with np.load(path, allow_pickle=False) as data:
            for q, estimator in enumerate(estimators):
                prefix = f"uav{q + 1}/"
                state = {k[len(prefix):]: data[k] for k in data.files if k.startswith(prefix)}
                if state:
                    estimator.set_state(state)
    except CheckpointError as exc:
        raise CheckpointError(f"learner.checkpoint cannot be restored: {exc.what}; {allowed}", path, exc.place) from exc
    except Exception as exc:  # noqa: BLE001 - a corrupt or foreign file, whatever numpy raises
        raise CheckpointError(f"learner.checkpoint cannot be restored ({type(exc).__name__}: {exc}); {allowed}",
                              path) from exc
    return True


_DEFLATE_MAX_RATIO = 1032  # the largest expansion deflate can encode


def _check_members(path: str | Path) -> None:
    """Every array of the .npz claims no more bytes than its zip member holds (bounded: headers only)."""
    try:
        on_disk = Path(path).stat().st_size
        with zipfile.ZipFile(path) as zf:
            for info in zf.infolist():
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                                   else np.lib.format.read_array_header_2_0)
                    shape, _fortran, dtype = read_header(fh)
                need = int(np.prod(shape, dtype=object)) * dtype.itemsize
                # The member's declared size is the file's word too: bound it by what is on disk, at
                # deflate's largest ratio (1032:1) when compressed.
                ratio = 1 if info.compress_type == zipfile.ZIP_STORED else _DEFLATE_MAX_RATIO
                holds = min(info.file_size, info.compress_size * ratio, on_disk * ratio)
                if need > holds:
                    raise CheckpointError(f"array of shape {shape} claims {need} bytes, its member holds "
                                          f"at most {holds}", path, f"member {info.filename}")
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        if isinstance(exc, CheckpointError):
            raise
        raise CheckpointError(f"not an .npz archive of arrays ({type(exc).__name__}: {exc})", path) from exc
