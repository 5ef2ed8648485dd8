"""Reproduce the paper's Figs. 1-4, and map when learning helps, on the in-process simulator.

    scripts/reproduce.sh [--quick] [--seeds N] [--out DIR] [--jobs J] [--only fig1,fig3]

Every (experiment, seed, variant) is one task, run on a local Dask cluster
of worker processes (the runner of ``scripts/sweep.sh``, :mod:`netuav_paper.sweep`);
progress goes to stderr. Writes to DIR (default
``results/``): ``summary.json`` (flat dotted keys, each ``{"mean", "std",
"n"}`` over seeds), ``results.json`` (every task's metrics and series),
``run.json`` (configuration, seeds, wall times), the PNG plots and
``report.md``. ``summary.json`` also holds ``source_digest``
(:mod:`netuav_paper.source_digest`) of the code that produced it.
"""

from __future__ import annotations

import os

# One BLAS thread per worker: the pool already uses every core. Must be set
# before numpy is imported (the workers inherit it).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, TextIO  # noqa: E402

from netuav_common.errors import ConfigError, NetuavError  # noqa: E402
from netuav_common.errors import report as report_error  # noqa: E402

from .config import EXPERIMENTS, ExperimentConfig, Task  # noqa: E402
from .runners import make_tasks  # noqa: E402
from .source_digest import source_digest  # noqa: E402
from .summary import summarize  # noqa: E402
from .sweep.runner import ProgressBar, dask_client, run_on_dask  # noqa: E402
from .sweep.table import finite_json  # noqa: E402
from .sweep.tasks import SweepTask, experiment_task  # noqa: E402
from .validity import validity_checks  # noqa: E402

__all__ = ["main", "parse_args", "run_tasks", "ProgressBar"]


def run_tasks(tasks: list[Task], jobs: int, stream: TextIO = sys.stderr, code_digest: str = "") -> list[dict[str, Any]]:
    """Run ``tasks`` on a local Dask cluster of ``jobs`` worker processes (:mod:`netuav_paper.sweep.runner`).

    Results come back in the order the tasks finish; a task that raises stops
    the reproduction (after the others have run) with its error.
    """
    results: list[dict[str, Any]] = []
    errors: list[str] = []

    def on_done(task: SweepTask, result: dict[str, Any] | None, error: str) -> None:
        if error:
            errors.append(f"{task.label}: {error}")
        elif result is not None:
            results.append(result)

    sweep_tasks = [experiment_task(t, code_digest) for t in tasks]
    with dask_client(None, jobs) as client:
        outcome = run_on_dask(client, sweep_tasks, on_done, stream)
    if outcome.interrupted:
        raise KeyboardInterrupt
    if errors:
        raise RuntimeError(f"{len(errors)} task(s) failed: " + "; ".join(errors))
    return results


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(prog="reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="2 seeds, short episodes, few iterations, budget 60")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds, 1..N (default 5; --quick: 2)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default results/)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: all cores)")
    p.add_argument("--only", default=",".join(EXPERIMENTS), help="comma-separated experiments (default all)")
    p.add_argument("--c", type=float, default=None, help="LS-SVR c (default 10)")
    p.add_argument("--length-scale", type=float, default=None, help="LS-SVR RBF length scale, m (default 1)")
    p.add_argument("--no-plots", action="store_true", help="write summary and report without plots")
    p.add_argument("--from-results", action="store_true",
                   help="do not run: rebuild summary, plots and report from OUT/results.json and OUT/run.json")
    args = p.parse_args(argv)
    if args.seeds is not None and args.seeds < 1:
        p.error("--seeds must be >= 1")
    unknown = set(args.only.split(",")) - set(EXPERIMENTS)
    if unknown:
        p.error(f"--only: unknown experiment(s) {sorted(unknown)}; choose from {', '.join(EXPERIMENTS)}")
    return args


def config_from_args(args: argparse.Namespace) -> ExperimentConfig:
    """The experiment configuration the arguments select."""
    if args.quick:
        config = ExperimentConfig.quick(args.seeds or 2)
    else:
        config = ExperimentConfig.full(args.seeds or 5)
    changes: dict[str, Any] = {}
    if args.c is not None:
        changes["learner_c"] = args.c
    if args.length_scale is not None:
        changes["learner_length_scale"] = args.length_scale
    return replace(config, **changes) if changes else config


def _read_json(path: Path, kind: type) -> Any:
    """A finished run's JSON file, or a :class:`ConfigError` naming it (missing, not JSON, wrong top level)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot be read ({exc.strerror or exc}); expected a finished run's file", path) from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        place = f"line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else None
        raise ConfigError(f"not JSON ({exc}); expected a finished run's file", path, place) from exc
    if not isinstance(doc, kind):
        raise ConfigError(f"expected a JSON {kind.__name__} at the top level", path, "top level")
    return doc


def _rebuild(out: Path, plots: bool) -> int:
    """Summary, plots and report again from a finished run's files."""
    results, run = _read_json(out / "results.json", list), _read_json(out / "run.json", dict)
    if not isinstance(run.get("config"), dict):
        raise ConfigError("expected the run's ExperimentConfig as a mapping", out / "run.json", "key config")
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in run["config"].items()}
    try:
        config = ExperimentConfig(**fields)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"not an ExperimentConfig this code knows ({exc})", out / "run.json", "key config") from exc
    summary = summarize(results, config)
    summary["source_digest"] = run.get("source_digest", "")
    (out / "summary.json").write_text(json.dumps(finite_json(summary), indent=2, sort_keys=True) + "\n")
    _write_report(out, summary, results, run, config, plots)
    print(f"reproduce: rebuilt {out / 'summary.json'} and {out / 'report.md'}", file=sys.stderr)
    return 0


def _write_report(out: Path, summary: dict[str, Any], results: list[dict[str, Any]], run: dict[str, Any],
                  config: ExperimentConfig, plots: bool) -> None:
    """``validity.json`` (:mod:`netuav_paper.validity`), the plots and ``report.md``."""
    from .report import write_report  # matplotlib only once the runs are done

    checks = [c.to_dict() for c in validity_checks(results, summary, config)]
    (out / "validity.json").write_text(json.dumps(finite_json(checks), indent=2) + "\n")
    write_report(out, summary, results, run, plots=plots, checks=checks)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scripts/reproduce.sh``."""
    args = parse_args(argv)
    if args.from_results:
        try:
            return _rebuild(args.out, plots=not args.no_plots)
        except NetuavError as exc:
            return report_error("reproduce", exc)
    config = config_from_args(args)
    experiments = tuple(e for e in EXPERIMENTS if e in args.only.split(","))
    tasks = make_tasks(config, experiments)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    jobs = max(1, min(args.jobs, len(tasks)))
    print(f"reproduce: {len(tasks)} tasks ({', '.join(experiments)}), seeds {list(config.seeds)}, "
          f"{jobs} processes, {'quick' if args.quick else 'full'} run -> {out}", file=sys.stderr)
    digest = source_digest()  # of the code that runs now, before anything can change it
    t0 = time.perf_counter()
    results = run_tasks(tasks, jobs, code_digest=digest)
    wall = time.perf_counter() - t0
    summary = summarize(results, config)
    summary["source_digest"] = digest
    run = {"mode": "quick" if args.quick else "full", "config": config.to_dict(), "seeds": list(config.seeds),
           "experiments": list(experiments), "jobs": jobs, "cpu_count": os.cpu_count(),
           "python": platform.python_version(), "wall_time_s": wall, "source_digest": digest,
           "task_wall_s": {f"{r['experiment']} {r['variant']} seed {r['seed']}": r["wall_s"] for r in results}}
    (out / "summary.json").write_text(json.dumps(finite_json(summary), indent=2, sort_keys=True) + "\n")
    (out / "results.json").write_text(json.dumps(finite_json(results)) + "\n")
    (out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
    _write_report(out, summary, results, run, config, not args.no_plots)
    print(f"reproduce: done in {wall:.0f} s; wrote {out / 'summary.json'}, {out / 'report.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
