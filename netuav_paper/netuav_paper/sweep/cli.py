"""Console script ``sweep``: run a study file on Dask, resumably.

    scripts/sweep.sh STUDY.yaml [--out DIR] [--scheduler tcp://HOST:PORT | --local N] [--resume] [--no-plots]

Writes to DIR (default ``results/sweeps/<study name>``): ``study.json``
(the study, the code digest, where it ran; ``finished`` and the times at the
end), ``results.csv`` and ``tasks/<task_key>.json`` as tasks finish, then the plots
and ``report.md`` (and, for a study of netuav_paper tasks, ``summary.json``
as ``scripts/reproduce.sh`` writes it). Exit 0 when every task succeeded, 1
when some failed (each recorded with its error), 2 for an invalid study or
arguments, 130 after Ctrl-C (the directory resumes with ``--resume``).
"""

from __future__ import annotations

import os

from .runner import WORKER_ENV

for _name, _value in WORKER_ENV.items():  # before numpy loads, here and in the local workers
    os.environ.setdefault(_name, _value)

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from ..source_digest import source_digest  # noqa: E402
from .runner import RunOutcome, dask_client, run_on_dask  # noqa: E402
from .study import Study, StudyError, load_study  # noqa: E402
from .table import ResultsTable, finite_json  # noqa: E402
from .tasks import SweepTask, flat_metrics  # noqa: E402

__all__ = ["main", "parse_args", "run_study"]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(prog="sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("study", type=Path, help="the study file (studies/*.yaml)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default results/sweeps/<name>)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, help="a running Dask scheduler, tcp://HOST:PORT")
    where.add_argument("--local", type=int, default=None,
                       help="a local cluster of N worker processes (default: one per core)")
    p.add_argument("--resume", action="store_true", help="continue in --out: skip the tasks that succeeded")
    p.add_argument("--no-plots", action="store_true", help="write the report without plots")
    args = p.parse_args(argv)
    if args.local is not None and args.local < 1:
        p.error("--local must be >= 1")
    if args.scheduler is not None and "://" not in args.scheduler:
        p.error(f"--scheduler must be an address such as tcp://127.0.0.1:8786, got {args.scheduler!r}")
    return args


def run_study(study: Study, out: Path, client: Any, resume: bool, stream: Any = sys.stderr) -> tuple[
        RunOutcome, ResultsTable]:
    """Run the study's tasks not yet done in ``out`` on ``client``; the table is written as they finish."""
    table = ResultsTable(out, [*study.parameters, *(("mode", "seed") if study.kind == "grid" else ("seed",))],
                         resume=resume, keep={t.key for t in study.tasks})
    done = table.done_keys()
    todo = [t for t in study.tasks if t.key not in done]
    if resume:
        stream.write(f"sweep: resuming: {len(done)} of {len(study.tasks)} tasks done, {len(todo)} to run"
                     + (f" ({table.dropped} rows of other code or study dropped)" if table.dropped else "") + "\n")

    def on_done(task: SweepTask, result: dict[str, Any] | None, error: str) -> None:
        metrics = {} if error or result is None else flat_metrics(result)
        if study.kind == "grid" and metrics:
            metrics = {k: metrics.get(k) for k in (*study.metrics, "wall_s")}
        table.add(task.key, task.label, task.params, error, metrics, result)

    outcome = run_on_dask(client, todo, on_done, stream) if todo else RunOutcome()
    return outcome, table


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scripts/sweep.sh``."""
    args = parse_args(argv)
    digest = source_digest()
    try:
        study = load_study(args.study, digest)
    except StudyError as exc:
        print(f"sweep: invalid study: {exc}", file=sys.stderr)
        return exc.exit_code
    out: Path = args.out or Path("results") / "sweeps" / study.name
    if (out / "results.csv").exists() and not args.resume:
        print(f"sweep: {out / 'results.csv'} exists: pass --resume to continue, or choose another --out",
              file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    local = args.local or os.cpu_count() or 1
    where = args.scheduler or f"a local cluster of {local} worker processes"
    print(f"sweep: study {study.name}: {len(study.tasks)} tasks on {where} -> {out}", file=sys.stderr)
    about: dict[str, Any] = {
        "name": study.name, "kind": study.kind, "study_file": str(args.study), "source_digest": digest,
        "tasks": len(study.tasks), "scheduler": args.scheduler, "local_workers": None if args.scheduler else local}
    (out / "study.json").write_text(json.dumps({**about, "finished": False}, indent=2) + "\n")
    try:
        with dask_client(args.scheduler, local) as client:
            outcome, table = run_study(study, out, client, args.resume)
    except KeyboardInterrupt:
        outcome, table = RunOutcome(interrupted=True), None
    if outcome.interrupted or table is None:
        print(f"sweep: interrupted; the finished tasks are in {out / 'results.csv'}: "
              f"scripts/sweep.sh {args.study} --out {out} --resume", file=sys.stderr)
        return 130
    about.update(finished=True, wall_time_s=outcome.wall_s, compute_time_s=outcome.compute_s)
    (out / "study.json").write_text(json.dumps(finite_json(about), indent=2) + "\n")
    from .report import write_study_report  # matplotlib only once the tasks are done

    write_study_report(out, study, table, plots=not args.no_plots)
    failed = sum(1 for row in table.rows.values() if row.get("error"))
    print(f"sweep: done: {len(table.rows)} tasks in the table, {failed} failed; this run {outcome.finished} tasks "
          f"in {outcome.wall_s:.1f} s; wrote {out / 'results.csv'}, {out / 'report.md'}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
