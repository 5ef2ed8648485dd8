"""scripts/bench.sh --quick runs and writes every documented key (finite, or null with a reason)."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_bench_quick(tmp_path):
    from bench.run_bench import EXPECTED_KEYS

    out = tmp_path / "bench"
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    proc = subprocess.run([str(REPO / "scripts" / "bench.sh"), "--quick", "--out", str(out)], env=env,
                          capture_output=True, text=True, timeout=240, start_new_session=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((out / "bench.json").read_text())
    results = doc["results"]
    for key in ("cpu_model", "cores_usable", "python", "blas", "osqp"):
        assert doc["machine"].get(key), key
    for key in EXPECTED_KEYS:
        assert key in results, key
        fig = results[key]
        if fig["median"] is None:
            assert fig.get("reason"), f"{key} is null without a reason"
        else:
            assert math.isfinite(fig["median"]) and math.isfinite(fig["p99"]), (key, fig)
    table = (out / "bench.md").read_text()
    assert "| key | median | p99 |" in table and "`mpc.solve_ms.n2`" in table
    assert (out / "bench.png").stat().st_size > 0
