"""Start a described graph, keep it alive for a while, stop it in order (ROS-free).

``python3 -m netuav_sim.launcher`` is what ``scripts/run_graph.sh`` runs
(after the bash side set up the environment and claimed a ROS domain):

* write ``<out>/experiment.yaml`` (:mod:`netuav_sim.experiment`), which the
  recorder keeps in the bag;
* start the nodes of :func:`netuav_sim.graph.graph_description` in order,
  each in a session of its own, its output in ``<out>/logs/<name>.log``;
  a node with a ``ready_log`` holds the next one back until that line shows;
* watch them for ``--duration`` s: one that exits early stops the run (exit 1);
  with ``--lockstep`` the duration is simulated time, and the run lasts
  until the lockstep clock (started last) exits: 0 when every tick was
  acknowledged, 1 with its error naming a node that stopped answering;
* stop them in reverse order (the recorder last): SIGINT to each process
  group, SIGKILL after ``STOP_TIMEOUT_S``; each exit code goes to
  ``<out>/logs/<name>.exit``; exit 1 unless every node exited 0.

SIGINT/SIGTERM to the launcher stops the graph the same way (exit 130).
:class:`ProcessGroup` is also the tests' helper (tests/support/processes.py).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from netuav_common.errors import NetuavError
from netuav_common.errors import report as report_error

from .experiment import write_experiment
from .graph import NodeLaunch, graph_description

__all__ = ["ProcessGroup", "node_command", "ros2_run_command", "main", "STOP_TIMEOUT_S"]

STOP_TIMEOUT_S = 10.0  # SIGINT, then SIGKILL after this long
READY_TIMEOUT_S = 120.0  # an ns3 relay imports ns-3 first
_REPO_RUN = Path(__file__).resolve().parents[2] / "scripts" / "bin" / "ros2_run"


def ros2_run_command(package: str, executable: str, args: Sequence[str] = ()) -> list[str]:
    """The command line of ``ros2 run PKG EXE ARGS``, or of the project's stand-in without the CLI."""
    if shutil.which("ros2"):
        return ["ros2", "run", package, executable, *args]
    return [shutil.which("ros2_run") or str(_REPO_RUN), package, executable, *args]


def node_command(node: NodeLaunch) -> list[str]:
    """The command line that starts ``node``."""
    return ros2_run_command(node.package, node.executable, [*node.arguments, *node.ros_args()])


class ProcessGroup:
    """Children started in sessions of their own, stopped (SIGINT, then SIGKILL) in reverse order."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, cmd: Sequence[str], env: dict[str, str], log: Path | None = None,
              stdout_pipe: bool = False) -> subprocess.Popen[str]:
        """Start ``cmd`` in a new session; output to ``log`` (or a pipe for stdout)."""
        log_file = open(log, "w") if log else None  # noqa: SIM115 - closed with the process
        stdout: Any
        stderr: Any
        if stdout_pipe:
            stdout, stderr = subprocess.PIPE, log_file
        else:
            stdout, stderr = (log_file or subprocess.DEVNULL), subprocess.STDOUT
        proc = subprocess.Popen(list(cmd), env=env, stdout=stdout, stderr=stderr, text=True,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def stop(self, proc: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = STOP_TIMEOUT_S) -> int:
        """Signal one child's process group and wait; escalate to SIGKILL after ``timeout``."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                print(f"[netuav] process group {proc.pid} did not stop on {signal.Signals(sig).name}; killing it",
                      file=sys.stderr, flush=True)
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(5)
        return proc.returncode

    def stop_all(self) -> list[int | None]:
        """Stop every child, the last started first; their exit codes in start order."""
        codes: list[int | None] = [None] * len(self.procs)
        for i in reversed(range(len(self.procs))):
            try:
                codes[i] = self.stop(self.procs[i])
            except subprocess.TimeoutExpired:  # unkillable (D state): go on with the others
                pass
        return codes

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


class _Interrupted(Exception):
    pass


def _wait_ready(proc: subprocess.Popen[str], log: Path, line: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if line in log.read_text(errors="replace"):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.1)
    return False


def bag_incomplete(bag: Path) -> str | None:
    """Why the recorded bag is incomplete (no bag, a failed write, no metadata.yaml), or None."""
    from netuav_bag.rosbag2 import incomplete_reason

    return incomplete_reason(bag) if bag.is_dir() else f"no bag directory {bag}"


CLOCK_NODE = "lockstep_clock"


def _exited_early(node: NodeLaunch, proc: subprocess.Popen[str], logs: Path) -> None:
    print(f"netuav: error: {node.name} exited early (exit {proc.returncode}); its log: {logs / node.name}.log",
          file=sys.stderr, flush=True)
    tail = (logs / f"{node.name}.log").read_text(errors="replace").splitlines()[-5:]
    print("\n".join(tail), file=sys.stderr, flush=True)


def run_graph(nodes: Sequence[NodeLaunch], out: Path, duration: float, env: dict[str, str] | None = None) -> int:
    """Start ``nodes`` in order, run for ``duration`` s, stop them in reverse order; the exit code.

    With a lockstep clock among ``nodes`` the run ends when the clock does instead (exit 0: done).
    """
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ if env is None else env)

    def interrupt(_signum: int, _frame: object) -> None:
        raise _Interrupted

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    group = ProcessGroup()
    code = 0
    try:
        for node in nodes:
            proc = group.start(node_command(node), {**env, **node.env}, log=logs / f"{node.name}.log")
            if node.ready_log and not _wait_ready(proc, logs / f"{node.name}.log", node.ready_log, READY_TIMEOUT_S):
                print(f"netuav: error: {node.name} not ready; its log: {logs / node.name}.log", file=sys.stderr)
                code = 1
                break
        lockstep = any(node.executable == CLOCK_NODE for node in nodes)
        end = math.inf if lockstep else time.monotonic() + duration
        done = False
        while code == 0 and not done and time.monotonic() < end:
            for node, proc in zip(nodes, group.procs):
                if proc.poll() is None:
                    continue
                if node.executable == CLOCK_NODE and proc.returncode == 0:
                    done = True  # every tick acknowledged: stop the graph
                    break
                _exited_early(node, proc, logs)
                code = 1
                break
            time.sleep(0.2)
    except _Interrupted:
        print("[netuav] interrupted: stopping the graph", file=sys.stderr, flush=True)
        code = 130
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):  # a second Ctrl-C must not cut the stop short
            signal.signal(sig, signal.SIG_IGN)
        codes = group.stop_all()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    failed = []
    for node, rc in zip(nodes, codes):
        try:
            (logs / f"{node.name}.exit").write_text(f"{rc}\n")
        except OSError as exc:  # the logs may share a full disk with the bag: the stop must still report
            print(f"netuav: warning: could not write {node.name}.exit ({exc}); exit {rc}", file=sys.stderr, flush=True)
        if rc != 0:
            failed.append(f"{node.name} (exit {rc})")
    print(f"bag: {out / 'bag'}", flush=True)
    incomplete = bag_incomplete(out / "bag") if any(n.executable == "recorder" for n in nodes) else None
    if incomplete is not None:
        print(f"netuav: warning: bag incomplete: {incomplete}", file=sys.stderr, flush=True)
    if failed and code == 0:
        print(f"netuav: error: not every node stopped cleanly: {' '.join(failed)}; logs in {logs}",
              file=sys.stderr, flush=True)
        code = 1
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """``python3 -m netuav_sim.launcher --config F --out DIR [--n-uav N] [--duration S] [--mode M] [--foxglove P]``."""
    parser = argparse.ArgumentParser(prog="netuav_sim.launcher", description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--n-uav", type=int, default=None)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--mode", default=None)
    parser.add_argument("--namespace", default="/")
    parser.add_argument("--foxglove", type=int, default=None, metavar="PORT")
    parser.add_argument("--fleet", action="store_true", help="all vehicles in one process")
    parser.add_argument("--lockstep", action="store_true",
                        help="run on simulated time, every tick acknowledged; --duration is simulated seconds")
    opts = parser.parse_args(argv)
    try:
        experiment = write_experiment(opts.config, Path(opts.out), opts.n_uav, opts.mode, opts.duration,
                                      clock="lockstep" if opts.lockstep else "realtime")
    except NetuavError as exc:
        return report_error("netuav_sim.launcher", exc)
    nodes = graph_description(opts.config, opts.out, opts.n_uav, opts.mode, opts.namespace, opts.foxglove,
                              fleet=opts.fleet, experiment=experiment, lockstep=opts.lockstep,
                              duration=opts.duration)
    n = opts.n_uav or sum(1 for node in nodes if node.executable == "vehicle")
    print(f"[netuav] scenario {Path(opts.config).name}: {n} UAVs for {opts.duration:g}s"
          f"{' of simulated time, in lockstep' if opts.lockstep else ''}"
          f"{', compensation ' + opts.mode if opts.mode else ''}, ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '')}; "
          f"logs in {Path(opts.out) / 'logs'}", file=sys.stderr, flush=True)
    if opts.foxglove is not None:
        print(f"[netuav] Foxglove: open ws://127.0.0.1:{opts.foxglove} in the app "
              "(layout: netuav_bag/config/foxglove_layout.json)", file=sys.stderr, flush=True)
    return run_graph(nodes, Path(opts.out), opts.duration)


if __name__ == "__main__":
    sys.exit(main())
