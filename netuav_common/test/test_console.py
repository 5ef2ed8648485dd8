"""run_main: a SIGINT while the node's module is still importing is a clean stop (exit 0, one line).

Real interpreters and real signals: the child imports a module that announces
itself and then takes its time, as rclpy, numpy and osqp do; the SIGINT comes
inside that import.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import netuav_common

COMMON_ROOT = str(Path(netuav_common.__file__).resolve().parents[1])

SLOW_MODULE = '''
import sys, time
print("importing", flush=True)
time.sleep(30)

def main():
    return 0
'''

DONE_MODULE = '''
def main():
    return 3
'''


def _child(tmp_path: Path, code: str) -> subprocess.Popen[str]:
    (tmp_path / "slow_start.py").write_text(SLOW_MODULE)
    (tmp_path / "quick_start.py").write_text(DONE_MODULE)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), COMMON_ROOT, os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _interrupt_while_importing(proc: subprocess.Popen[str]) -> tuple[int, str]:
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "importing"
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=20)
    return proc.returncode, err


def test_sigint_during_the_import_is_a_clean_stop(tmp_path: Path) -> None:
    proc = _child(tmp_path, "import sys; from netuav_common.console import run_main; "
                            "sys.exit(run_main('slow_start', 'slow'))")
    code, err = _interrupt_while_importing(proc)
    assert code == 0, err
    assert err.strip().splitlines() == ["slow: stopped while starting (SIGINT before the node ran; nothing to save)"]


def test_without_it_the_same_sigint_kills_the_process(tmp_path: Path) -> None:
    # The control: a bare import dies of the signal (status -2) with a traceback.
    code, err = _interrupt_while_importing(_child(tmp_path, "import slow_start"))
    assert code == -signal.SIGINT
    assert "KeyboardInterrupt" in err


def test_main_s_exit_code_passes_through(tmp_path: Path) -> None:
    proc = _child(tmp_path, "import sys; from netuav_common.console import run_main; "
                            "sys.exit(run_main('quick_start', 'quick'))")
    _out, err = proc.communicate(timeout=20)
    assert proc.returncode == 3, err
    assert err == ""
