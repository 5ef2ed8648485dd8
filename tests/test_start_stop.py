"""A node stopped while it is still starting exits cleanly: the real console scripts, SIGINT mid-import.

The launcher (and Ctrl-C) may stop a graph whose nodes are still importing
rclpy, numpy, osqp or pybullet: 0.5-3 s, longer on a busy machine. Each node
here is started as the launcher starts it (``ros2 run`` or its stand-in, own
session) with ``PYTHONPROFILEIMPORTTIME=1``, so that its stderr shows each
import as it completes; when ``rclpy`` is in, the process group gets SIGINT,
as ``ProcessGroup.stop`` sends it, with the node's heavier imports still to
come. The node must exit 0 with its one "stopped while starting" line and no
traceback. The control runs the same module without the console script
(``python -m``): it dies of the signal, so the SIGINT did land in the imports.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from support.domains import claim_domain
from support.processes import REPO, ros2_run_command, ros_env

STEP = str(REPO / "netuav_sim" / "config" / "step.yaml")
RCLPY_IMPORTED = re.compile(r"^import time:.*\|\s+rclpy$")


def _interrupt_after_rclpy(cmd: list[str], domain: int) -> tuple[int, str]:
    """Start ``cmd``, SIGINT its process group once rclpy is imported; its exit code and stderr after that."""
    env = ros_env(domain, PYTHONPROFILEIMPORTTIME="1")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stderr is not None
        for line in proc.stderr:
            if RCLPY_IMPORTED.match(line.rstrip()):
                os.killpg(proc.pid, signal.SIGINT)
                break
        else:
            pytest.fail(f"{cmd}: stderr ended before rclpy was imported (exit {proc.wait(10)})")
        _out, rest = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    after = "\n".join(line for line in rest.splitlines() if not line.startswith("import time:"))
    return proc.returncode, after


@pytest.mark.parametrize(("package", "executable", "args"), [
    ("netuav_ground", "ground_station", ["--ros-args", "--params-file", STEP]),
    ("netuav_netem", "delay_relay", ["--ros-args", "--params-file", STEP]),
    ("netuav_vehicle", "fleet", ["--n-uav", "2", "--ros-args", "--params-file", STEP]),
    ("netuav_bag", "recorder", ["--ros-args", "-p", "output:=OUT"]),
])
def test_sigint_while_importing_is_a_clean_stop(package: str, executable: str, args: list[str],
                                                tmp_path: Path) -> None:
    args = [a.replace("OUT", str(tmp_path / "bag")) for a in args]
    with claim_domain() as domain:
        code, after = _interrupt_after_rclpy(ros2_run_command(package, executable, args), domain)
    assert code == 0, after
    assert f"{executable}: stopped while starting" in after
    assert "Traceback" not in after, after
    assert not (tmp_path / "bag").exists()  # the recorder never got as far as its bag


def test_control_the_module_itself_dies_of_that_sigint() -> None:
    with claim_domain() as domain:
        code, after = _interrupt_after_rclpy(
            [sys.executable, "-m", "netuav_ground.ground_station_node", "--ros-args", "--params-file", STEP], domain)
    assert code == -signal.SIGINT, after
    assert "KeyboardInterrupt" in after
