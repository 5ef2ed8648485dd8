"""Keyed, pure sweep tasks and the function a Dask worker runs on them.

A task's key is ``sha256`` over the canonical JSON of everything that
decides its result (the resolved scenario and protocol of a grid task; the
experiment, seed, variant and configuration of a netuav_paper task, whose
scenario is built in code from exactly those) followed by the code digest.
Its random streams come from the scenario seed and the episode index alone
(:class:`~netuav_sim.simulator.Simulator`), never from the key, the worker or
the order, so the same task gives the same numbers wherever and whenever it runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from netuav_sim.scenario import Scenario

from ..config import ExperimentConfig, Task
from ..protocol import learned_then_tested_metrics
from ..runners import run_task

__all__ = ["GRID_METRICS", "GridRun", "SweepTask", "execute", "experiment_task", "flat_metrics", "grid_task",
           "task_key"]

#: What a grid task measures on its test episode (and its training), one number each.
GRID_METRICS = ("tracking_error_m", "input_chattering", "estimation_error_m", "final_train_error_m",
                "downlink_delay_mean_s", "downlink_delay_std_s", "observation_age_mean_s", "observation_age_std_s",
                "samples_kept", "fallbacks", "step_ms", "episode_update_s")
_TEST_EPISODE = ExperimentConfig().test_episode  # the experiments' common test episode index


@dataclass(frozen=True)
class GridRun:
    """One grid task: train a method that learns for ``episodes`` episodes of ``duration_s``, then test it."""

    scenario: Scenario
    episodes: int
    duration_s: float

    def resolved(self) -> dict[str, Any]:
        """Everything the result depends on, JSON-able."""
        s = self.scenario
        return {"shared": s.shared, "ground": s.ground, "vehicle": s.vehicle, "relay": s.relay,
                "simulation": s.simulation, "base_dir": str(s.base_dir) if s.base_dir else None,
                "episodes": self.episodes, "duration_s": self.duration_s, "test_episode": _TEST_EPISODE}


@dataclass(frozen=True)
class SweepTask:
    """A task of a study: its key, a label for the progress bar, its table parameters and what to run."""

    key: str
    label: str
    params: Mapping[str, Any]
    payload: Task | GridRun
    cost: float = 1.0  # rough relative run time (the progress bar's ETA)


def task_key(resolved: Mapping[str, Any], code_digest: str) -> str:
    """``sha256`` hex of the canonical JSON of ``resolved``, then the code digest."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode() + b"\0" + code_digest.encode()).hexdigest()


def experiment_task(task: Task, code_digest: str) -> SweepTask:
    """A netuav_paper task as a sweep task."""
    resolved = {"experiment": task.experiment, "seed": task.seed, "variant": task.variant,
                "config": task.config.to_dict()}
    return SweepTask(key=task_key(resolved, code_digest), label=task.label,
                     params={"experiment": task.experiment, "variant": task.variant, "seed": task.seed},
                     payload=task, cost=task.cost())


def grid_task(run: GridRun, params: Mapping[str, Any], code_digest: str) -> SweepTask:
    """A grid point x mode x seed as a sweep task; ``params`` are its table columns."""
    shown = " ".join(f"{k.split('.')[-1]}={_short(v)}" for k, v in params.items()
                     if k not in ("mode", "seed") and v is not None)
    label = f"{params['mode']} seed {params['seed']} {shown}".strip()
    return SweepTask(key=task_key(run.resolved(), code_digest), label=label, params=dict(params), payload=run,
                     cost=(run.episodes + 1) * run.duration_s)  # the training episodes and the test one


def _short(value: Any) -> str:
    if isinstance(value, list):
        return ",".join(str(v).removeprefix("crazyflie_") for v in dict.fromkeys(value))
    return str(value)


def execute(payload: Task | GridRun) -> dict[str, Any]:
    """Run one task (on a Dask worker): its metrics, training record and ``wall_s``."""
    if isinstance(payload, Task):
        return run_task(payload)
    t0 = time.perf_counter()
    config = ExperimentConfig(test_episode=_TEST_EPISODE)
    out = learned_then_tested_metrics(payload.scenario, payload.episodes, payload.duration_s, config)
    train = out.get("train_error_m", [])
    out["final_train_error_m"] = float(train[-1]) if train else math.nan
    out["wall_s"] = time.perf_counter() - t0
    return out


def flat_metrics(result: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The scalar entries of a result, nested mappings flattened with dots; lists and series left out."""
    out: dict[str, Any] = {}
    for key, value in result.items():
        if not prefix and (key.startswith("series") or key in ("experiment", "seed", "variant")):
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flat_metrics(value, name + "."))
        elif isinstance(value, (bool, int, float, str)) or value is None:
            out[name] = value
    return out
