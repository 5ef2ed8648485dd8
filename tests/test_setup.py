"""scripts/setup.sh on a machine it cannot serve ends with one clear message."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from support.processes import REPO


def _fake_python(directory: Path, version: str) -> None:
    directory.mkdir()
    for name in ("python3", "python3.11"):
        script = directory / name
        script.write_text(f'#!/bin/sh\necho "Python {version}"\nexit 1\n')
        script.chmod(0o755)


def test_unsupported_interpreter_gives_one_clear_message(tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True, timeout=60)
    # The working tree's scripts, so that the test checks what is being changed.
    shutil.copytree(REPO / "scripts", clone / "scripts", dirs_exist_ok=True)
    fake = tmp_path / "bin"
    _fake_python(fake, "3.10.2")
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "ROS_DISTRO", "NETUAV_PYTHON")}
    env["PATH"] = f"{fake}:/usr/bin:/bin"
    env["NETUAV_ROS_SETUP"] = str(tmp_path / "no-ros" / "setup.bash")
    proc = subprocess.run([str(clone / "scripts" / "setup.sh")], env=env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode != 0
    errors = [line for line in proc.stderr.splitlines() if line.startswith("netuav: error:")]
    assert len(errors) == 1, proc.stderr
    assert "CPython 3.11" in errors[0] and "/opt/ros/jazzy" in errors[0]
    assert not (clone / "ros2_ws" / ".venv").exists()


def test_unreachable_registry_gives_one_clear_message(tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True, timeout=60)
    shutil.copytree(REPO / "scripts", clone / "scripts", dirs_exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "ROS_DISTRO") and not k.startswith("PIP_")}
    env.update(NETUAV_ROS_SETUP=str(tmp_path / "no-ros" / "setup.bash"),
               PIP_CONFIG_FILE=os.devnull,  # no mirrors or local wheel directories from the machine's pip.conf
               PIP_NO_CACHE_DIR="1", PIP_RETRIES="0", PIP_TIMEOUT="3",
               PIP_INDEX_URL="http://127.0.0.1:9/simple")  # loopback, nothing listens: refused at once
    proc = subprocess.run([str(clone / "scripts" / "setup.sh")], env=env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode != 0
    errors = [line for line in proc.stderr.splitlines() if line.startswith("netuav: error:")]
    assert len(errors) == 1, proc.stderr
    assert "PyPI" in errors[0] and "requirements.txt" in errors[0]
    assert not (clone / "ros2_ws" / ".venv").exists()
