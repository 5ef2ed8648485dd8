"""Hostile study files under the error contract: one line naming the file, exit code 2, never a traceback.

The study reader's share of netuav_sim's test_hostile_configs.py (scenarios,
traces and checkpoints are tested there).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from netuav_paper.sweep.study import StudyError, load_study

#: kind -> (content of the damaged study file, text the line must hold)
CORPUS = {
    "study_not_yaml": ("name: [\n", "not valid YAML"),
    "study_unknown_key": ("name: x\nexperiment: fig1\nseeds: 1\nfoo: 1\n", "unknown key"),
    "study_bad_seeds": ("name: x\nexperiment: fig1\nseeds: -1\n", "seeds must be >= 1"),
}


@pytest.mark.parametrize("kind", sorted(CORPUS))
def test_damaged_study_is_one_line(kind: str, tmp_path: Path) -> None:
    content, text = CORPUS[kind]
    path = tmp_path / "st.yaml"
    path.write_text(content)
    with pytest.raises(StudyError) as err:
        load_study(path, "d")
    line = str(err.value)
    assert "\n" not in line and str(path) in line and text in line, line
    assert err.value.exit_code == 2


def test_sweep_cli_prints_one_line_and_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("name: [\n")
    proc = subprocess.run([sys.executable, "-m", "netuav_paper.sweep.cli", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("pybullet build time")]  # C import
    assert len(lines) == 1 and "not valid YAML" in lines[0] and "Traceback" not in proc.stderr, proc.stderr
