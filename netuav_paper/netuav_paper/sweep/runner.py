"""Run keyed tasks on Dask distributed: a local cluster of worker processes, or a scheduler's workers.

Each task is one ``client.submit`` of :func:`~netuav_paper.sweep.tasks.execute`
(no retries: a task that raises is recorded with its error). Dask itself
reruns the task of a worker that died on another worker, up to
``distributed.scheduler.allowed-failures`` times (then the task fails with
``KilledWorker``, recorded as its error). Results are handed to ``on_done`` as
they finish (``as_completed``), in this process, so that they can be written
to disk at once. Workers run one thread each; the nanny starts them with
``OPENBLAS_NUM_THREADS=1`` and friends (``distributed.nanny.pre-spawn-environ``).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from .tasks import SweepTask, execute

__all__ = ["ProgressBar", "RunOutcome", "dask_client", "run_on_dask"]

#: Environment of every worker process: one BLAS thread (the cluster already uses every core).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

OnDone = Callable[[SweepTask, "dict[str, Any] | None", str], None]


class ProgressBar:
    """Plain-text progress: ``[#####-----] 12/40 fig2 online seed 3 | 1 failed, 2 running, ETA 30 s (12 s)``.

    Parameters
    ----------
    total : int
        Number of tasks.
    stream : TextIO
        Where to write (stderr); on a terminal the line is redrawn in place.
    width : int
        Bar width in characters.
    total_cost : float, optional
        The tasks' summed relative costs (:attr:`SweepTask.cost`; default one
        per task). The ETA is the elapsed time per unit of cost done times
        the cost left: the heaviest tasks go first, so a count of tasks alone
        would read high early on.
    """

    def __init__(self, total: int, stream: TextIO, width: int = 20, total_cost: float | None = None) -> None:
        self.total, self.stream, self.width = total, stream, width
        self.total_cost = float(total if total_cost is None else total_cost)
        self.done_cost = 0.0
        self.done = 0
        self.failed = 0
        self.running = 0
        self.start = time.perf_counter()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())

    def render(self, label: str) -> str:
        """The progress line after ``self.done`` tasks, the latest being ``label``."""
        filled = self.width * self.done // self.total if self.total else self.width
        elapsed = time.perf_counter() - self.start
        left = self.total - self.done
        cost_left = max(self.total_cost - self.done_cost, 0.0)
        eta = f"ETA {elapsed / self.done_cost * cost_left:.0f} s" if self.done_cost > 0 and left else \
            "ETA -" if left else "done"
        return (f"[{'#' * filled}{'-' * (self.width - filled)}] {self.done}/{self.total} {label} | "
                f"{self.failed} failed, {self.running} running, {eta} ({elapsed:.0f} s)")

    def update(self, label: str, failed: bool = False, running: int = 0, cost: float = 1.0) -> None:
        """Count one more finished task of ``cost`` (``failed`` if it raised) and print the line."""
        self.done += 1
        self.done_cost += cost
        self.failed += int(failed)
        self.running = running
        line = self.render(label)
        if self.tty:
            end = "\n" if self.done == self.total else ""
            self.stream.write("\r\033[K" + line + end)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


@dataclass
class RunOutcome:
    """What one run did: tasks finished, failed, the wall time and the summed task compute time."""

    finished: int = 0
    failed: int = 0
    wall_s: float = 0.0
    compute_s: float = 0.0
    interrupted: bool = False


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, local: int = 2, quiet: bool = True) -> Iterator[Any]:
    """A Dask client: connected to ``scheduler`` (``tcp://HOST:PORT``), or to a local cluster of ``local`` processes.

    The local cluster listens on 127.0.0.1 only, without a dashboard; its
    workers are processes with one thread each and the environment of
    :data:`WORKER_ENV`.
    """
    for name, value in WORKER_ENV.items():
        os.environ.setdefault(name, value)
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    # Dask's statistical profiler samples every worker thread's stack every 10 ms: on these
    # pure-Python tasks it cost 5-17 % (a map task: 12.75 s without it, 13.1-13.4 s with it).
    with dask.config.set({"distributed.nanny.pre-spawn-environ": {**env, **WORKER_ENV},
                          "distributed.worker.profile.enabled": False}):
        # The workers inherit an ignored SIGINT: Ctrl-C (sent to the whole process group) reaches this
        # process alone, which cancels the tasks and closes the cluster in order.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(n_workers=local, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=50 if quiet else 30)
        finally:
            signal.signal(signal.SIGINT, previous)
        with cluster, Client(cluster) as client:
            yield client


def _error_text(exc: BaseException) -> str:
    """One line: the exception type and message (the traceback goes to the task's JSON)."""
    text = f"{type(exc).__name__}: {exc}".replace("\n", " ").replace("\r", " ")
    return text[:500]


def run_on_dask(client: Any, tasks: Sequence[SweepTask], on_done: OnDone, stream: TextIO = sys.stderr,
                bar: ProgressBar | None = None) -> RunOutcome:
    """Run ``tasks`` (in order of priority) on ``client``'s workers; ``on_done(task, result, error)`` for each.

    ``error`` is empty for a task that succeeded; for one that raised it is
    one line and ``result`` is ``{"traceback": ...}``.

    Ctrl-C cancels what is still queued or running and returns with
    ``interrupted`` set: every task handed to ``on_done`` so far is kept.
    """
    from distributed import as_completed

    outcome = RunOutcome()
    bar = bar or ProgressBar(len(tasks), stream, total_cost=sum(task.cost for task in tasks))
    t0 = time.perf_counter()
    futures = {}
    for i, task in enumerate(tasks):
        fut = client.submit(execute, task.payload, key=f"netuav-{task.key}", priority=len(tasks) - i, retries=0,
                            pure=False)
        futures[fut.key] = (fut, task)
    threads = max(1, sum(client.nthreads().values()))
    pending = len(futures)
    try:
        for fut in as_completed([f for f, _ in futures.values()]):
            task = futures[fut.key][1]
            pending -= 1
            if fut.status == "finished":
                result = fut.result()
                outcome.compute_s += float(result.get("wall_s", 0.0))
                error = ""
            else:
                try:
                    exc, where = fut.exception(), fut.traceback()
                except asyncio.CancelledError as cancelled:  # the scheduler dropped it (e.g. it restarted)
                    exc, where = cancelled, None
                error = _error_text(exc)
                outcome.failed += 1
                tb = "".join(traceback.format_exception(type(exc), exc, where))
                result = {"traceback": tb}
            on_done(task, result, error)
            if error:
                stream.write(f"sweep: task {task.label} failed: {error}\n")
            outcome.finished += 1
            fut.release()
            bar.update(task.label, failed=bool(error), running=min(pending, threads), cost=task.cost)
    except KeyboardInterrupt:
        outcome.interrupted = True
        client.cancel([f for f, _ in futures.values()], force=True)
    outcome.wall_s = time.perf_counter() - t0
    return outcome
