"""scripts/sweep.sh on Dask: a local cluster and a separately started scheduler with two workers.

The scheduler and the workers are started here as a user would on a cluster
(``dask scheduler``, ``dask worker``), on 127.0.0.1 only, without dashboards;
they are stopped by their process groups. Tables are compared without the
columns that time the run.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from support.domains import claim_domain
from support.processes import REPO, ros_env, run_script, wait_until

SWEEP = REPO / "scripts" / "sweep.sh"
SMOKE = REPO / "studies" / "smoke.yaml"
TIMING = {"wall_s"}
# 12 tasks of 20 s episodes (a few tenths of a second each): long enough to kill a worker or press Ctrl-C mid-study.
LONGER = """
name: longer
base: {paper: step}
grid:
  relay.downlink.delay.mean: [0.5, 1.5, 2.5]
modes: [linear, online]
seeds: 2
protocol: {episodes: 1, duration: 20.0}
metrics: [tracking_error_m, estimation_error_m, final_train_error_m]
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _table(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as f:
        rows = [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]
    return sorted(rows, key=lambda r: r["task_key"])


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes (one thread each) on 127.0.0.1; yields the address."""
    with claim_domain() as domain:
        env = ros_env(domain)
        port = _free_port()
        address = f"tcp://127.0.0.1:{port}"
        logs = tmp_path_factory.mktemp("dask")
        dask = str(Path(sys.executable).with_name("dask"))
        procs = []
        try:
            procs.append(subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], env=env,
                stdout=subprocess.DEVNULL, stderr=(logs / "scheduler.log").open("w"), start_new_session=True))
            for name in ("w1", "w2"):
                procs.append(subprocess.Popen(
                    [dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
                     "--no-dashboard", "--name", name], env=env, stdout=subprocess.DEVNULL,
                    stderr=(logs / f"{name}.log").open("w"), start_new_session=True))
            from distributed import Client

            with Client(address, timeout="30s") as client:
                client.wait_for_workers(2, timeout=60)
                yield address, client, env
        finally:
            for proc in reversed(procs):
                _stop(proc)


def test_smoke_study_local_equals_scheduler(cluster, tmp_path):
    """studies/smoke.yaml with --local 2 and against the scheduler: identical tables, every task succeeded."""
    address, client, env = cluster
    # The workers run one BLAS thread (the nanny's environment), as the local cluster's do.
    assert set(client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS")).values()) == {"1"}
    local = run_script([str(SWEEP), str(SMOKE), "--local", "2", "--out", str(tmp_path / "local")], env, 180)
    assert local.returncode == 0, local.stderr[-3000:]
    remote = run_script([str(SWEEP), str(SMOKE), "--scheduler", address, "--out", str(tmp_path / "remote")],
                        env, 180)
    assert remote.returncode == 0, remote.stderr[-3000:]
    a, b = _table(tmp_path / "local"), _table(tmp_path / "remote")
    assert len(a) == 36 and all(r["error"] == "" for r in a)
    assert a == b
    assert {r["mode"] for r in a} == {"linear", "online"} and {r["seed"] for r in a} == {"1", "2", "3"}
    assert all(float(r["tracking_error_m"]) > 0 for r in a)
    for out in (tmp_path / "local", tmp_path / "remote"):
        assert len(list((out / "tasks").glob("*.json"))) == 36
        report = (out / "report.md").read_text()
        assert "36 of 36 tasks" in report and "### tracking_error_m" in report
        assert (out / "tracking_error_m.png").read_bytes()[:4] == b"\x89PNG"
    assert "] 36/36" in local.stderr and "0 failed" in local.stderr
    # Resuming a finished study runs nothing.
    resume = [str(SWEEP), str(SMOKE), "--local", "1", "--out", str(tmp_path / "local"), "--resume"]
    again = run_script(resume, env, 120)
    assert again.returncode == 0 and "36 of 36 tasks done, 0 to run" in again.stderr, again.stderr[-2000:]
    assert _table(tmp_path / "local") == a


def test_worker_kill_and_resume_complete(cluster, tmp_path):
    """A worker SIGKILLed mid-task: its task reruns elsewhere. Ctrl-C: exit 130, --resume completes. Same tables."""
    address, client, env = cluster
    study = tmp_path / "longer.yaml"
    study.write_text(LONGER)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([str(SWEEP), str(study), "--scheduler", address, "--out", str(killed)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    victim = None
    try:
        def busy_worker():
            if not (killed / "results.csv").exists() or len(_table(killed)) < 2:
                return None
            processing = {w: keys for w, keys in client.processing().items() if keys}
            return next(iter(processing.items()), None)

        assert wait_until(lambda: busy_worker() is not None, 120), "no task was ever processing"
        victim = busy_worker()
        assert victim is not None
        pids = client.run(os.getpid)
        os.kill(pids[victim[0]], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=180)
    finally:
        _stop(proc)
    assert proc.returncode == 0, stderr[-3000:]
    # The worker did die, and its nanny started a new one.
    assert wait_until(lambda: len(pids2 := client.run(os.getpid)) == 2 and pids[victim[0]] not in pids2.values(), 60)
    rows = _table(killed)
    assert len(rows) == 12 and all(r["error"] == "" for r in rows), rows
    # The task the killed worker was running is in the table, done (elsewhere, or there after the nanny's restart).
    assert {str(k).removeprefix("netuav-") for k in victim[1]} <= {r["task_key"] for r in rows}

    # Ctrl-C (SIGINT to the whole process group, as a terminal sends it) on a local cluster, then --resume.
    # A terminal's foreground job takes SIGINT; a job started in the background of a non-interactive shell
    # inherits it ignored (and Python then never raises KeyboardInterrupt), so the sweep starts with the
    # terminal's disposition whatever started this suite.
    resumed = tmp_path / "resumed"
    cmd = [str(SWEEP), str(study), "--local", "2", "--out", str(resumed)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert wait_until(lambda: (resumed / "results.csv").exists() and len(_table(resumed)) >= 3, 120)
        done_at_sigint = len(_table(resumed))
        assert proc.poll() is None, f"the sweep ended before the SIGINT ({done_at_sigint} rows seen)"
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop(proc)
    assert proc.returncode == 130, f"SIGINT after {done_at_sigint} of 12 tasks:\n{stderr[-3000:]}"
    assert "--resume" in stderr
    partial = _table(resumed)
    assert 3 <= len(partial) < 12 and all(r["error"] == "" for r in partial)
    again = run_script([*cmd, "--resume"], env, 180)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"{len(partial)} of 12 tasks done, {12 - len(partial)} to run" in again.stderr
    assert _table(resumed) == rows


def test_a_task_that_raises_is_recorded_and_the_others_finish(cluster, tmp_path):
    """A task whose experiment raises gets its error in the table; the study goes on."""
    from netuav_paper.config import Task
    from netuav_paper.sweep.cli import run_study
    from netuav_paper.sweep.study import parse_study
    from netuav_paper.sweep.tasks import experiment_task

    _, client, _ = cluster
    study = parse_study({"name": "f", "experiment": "fig1", "config": "quick", "seeds": 1,
                         "overrides": {"fig1_delays": [0.5], "fig1_duration_s": 5.0}}, "sha256:test")
    assert study.config is not None
    bad = experiment_task(Task("fig1", 1, "not-a-delay", study.config), "sha256:test")  # float() of it raises
    study = replace(study, tasks=(bad, *study.tasks))
    outcome, table = run_study(study, tmp_path, client, resume=False)
    assert outcome.finished == 3 and outcome.failed == 1
    rows = {r["task_key"]: r for r in _table(tmp_path)}
    assert rows[bad.key]["error"].startswith("ValueError: could not convert string to float: 'not-a-delay'")
    doc = json.loads((tmp_path / "tasks" / f"{bad.key}.json").read_text())
    assert "Traceback" in doc["result"]["traceback"] and "run_fig1" in doc["result"]["traceback"]
    good = [r for k, r in rows.items() if k != bad.key]
    assert len(good) == 2 and all(r["error"] == "" and float(r["settling_time_s"]) > 0 for r in good)


def test_an_experiment_task_on_dask_equals_run_task_in_process(cluster):
    """Dask runs netuav_paper's tasks unchanged: the same numbers as run_task here, on the quick config."""
    from netuav_paper.config import ExperimentConfig
    from netuav_paper.runners import make_tasks, run_task
    from netuav_paper.sweep.tasks import execute

    _, client, _ = cluster
    config = replace(ExperimentConfig.quick(1), fig1_duration_s=5.0, fig2_duration_s=5.0, fig2_train_episodes=1)
    tasks = [t for t in make_tasks(config, ("fig1", "fig2")) if t.variant in ("1", "online")]
    assert len(tasks) == 2
    remote = client.gather([client.submit(execute, t, pure=False) for t in tasks])
    for task, theirs in zip(tasks, remote):
        ours = run_task(task)
        for result in (ours, theirs):
            result.pop("wall_s")
            result.pop("step_ms", None)
            result.pop("episode_update_s", None)
            result.pop("learner_update_s", None)
        assert theirs == ours, task.label


def test_an_experiment_study_writes_reproduces_summary(cluster, tmp_path):
    """A fig1 study on the workers: summary.json is paper.summary.summarize of run_task here, key for key."""
    from netuav_paper.runners import run_task
    from netuav_paper.summary import summarize
    from netuav_paper.sweep.cli import run_study
    from netuav_paper.sweep.report import write_study_report
    from netuav_paper.sweep.study import experiment_tasks, parse_study
    from netuav_paper.sweep.table import finite_json

    _, client, _ = cluster
    study = parse_study({"name": "f", "experiment": "fig1", "config": "quick", "seeds": 2,
                         "overrides": {"fig1_delays": [0.0, 1.0], "fig1_duration_s": 5.0}}, "sha256:test")
    outcome, table = run_study(study, tmp_path, client, resume=False)
    assert outcome.finished == 8 and outcome.failed == 0
    write_study_report(tmp_path, study, table, plots=False)
    assert study.config is not None
    here = finite_json(summarize([run_task(t) for t in experiment_tasks(study)], study.config))
    theirs = json.loads((tmp_path / "summary.json").read_text())
    assert "fig1.overshoot_m.1.0" in theirs and theirs == here


def test_invalid_study_exits_2_with_one_line(tmp_path):
    with claim_domain() as domain:
        study = tmp_path / "bad.yaml"
        study.write_text(LONGER.replace("[linear, online]", "[linear, telepathy]"))
        proc = run_script([str(SWEEP), str(study), "--local", "1", "--out", str(tmp_path / "o")], ros_env(domain), 120)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.startswith("sweep:")]
    assert len(lines) == 1 and "telepathy" in lines[0] and "bad.yaml" in lines[0], proc.stderr[-2000:]
    assert not (tmp_path / "o").exists()
