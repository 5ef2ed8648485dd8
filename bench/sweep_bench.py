"""Sweep runner benchmark: tasks per second on a local Dask cluster of 1 and 2 workers, and its overhead.

One small grid study (the paper's step, online LS-SVR, downlink means 0.5,
1.5 and 2.5 s x 4 seeds = 12 tasks, 2 training episodes and a test of 60 s
each: about 2-3 s of compute per task) runs through
:func:`netuav_paper.sweep.cli.run_study` exactly as ``scripts/sweep.sh`` runs
it (results streamed to ``results.csv`` and per-task JSON). The clock runs
from the first submit to the last result written; the cluster's start and
each worker's first imports (done before, by a warm-up call on every worker)
are not timed.

``sweep.tasks_per_s.local1`` / ``.local2``
    tasks finished per wall second with 1 and 2 worker processes.
``sweep.overhead_fraction``
    on 1 worker, (wall time - summed task compute time) / summed task
    compute time: scheduling, transfer and table I/O over the work
    (target < 0.05). With 1 worker nothing runs concurrently, so the
    difference is the runner's alone.

``--quick``: 4 tasks of 5 s episodes, 1 training episode.
"""

from __future__ import annotations

import io
import tempfile
from pathlib import Path
from typing import Any

from .common import figure


def _study(quick: bool) -> dict[str, Any]:
    return {"name": "bench", "base": {"paper": "step"},
            "grid": {"relay.downlink.delay.mean": [0.5, 1.5] if quick else [0.5, 1.5, 2.5]},
            "modes": ["online"], "seeds": 2 if quick else 4,
            "protocol": {"episodes": 1, "duration": 5.0} if quick else {"episodes": 2, "duration": 60.0},
            "metrics": ["tracking_error_m"]}


def _warm_up() -> bool:
    import netuav_paper.sweep.tasks  # noqa: F401 - the worker's first imports (pybullet, osqp, scipy)

    return True


def run(quick: bool) -> dict[str, Any]:
    from netuav_paper.source_digest import source_digest
    from netuav_paper.sweep.cli import run_study
    from netuav_paper.sweep.runner import dask_client
    from netuav_paper.sweep.study import parse_study

    study = parse_study(_study(quick), source_digest())
    out: dict[str, Any] = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory(prefix="netuav-sweep-bench-") as tmp, dask_client(None, workers) as client:
            client.run(_warm_up)
            outcome, _ = run_study(study, Path(tmp), client, resume=False, stream=io.StringIO())
        if outcome.failed or outcome.finished != len(study.tasks):
            raise RuntimeError(f"sweep bench: {outcome.failed} of {len(study.tasks)} tasks failed")
        out[f"sweep.tasks_per_s.local{workers}"] = figure(
            [outcome.finished / outcome.wall_s], "tasks/s", tasks=outcome.finished, wall_s=outcome.wall_s,
            compute_s=outcome.compute_s, workers=workers)
        if workers == 1:
            out["sweep.overhead_fraction"] = figure(
                [(outcome.wall_s - outcome.compute_s) / outcome.compute_s], "fraction", wall_s=outcome.wall_s,
                compute_s=outcome.compute_s, tasks=outcome.finished)
    return out
