"""Exhaustion benchmark: the timing and memory targets of the resource-exhaustion runs (root only).

The runs are the tests' own (tests/support/exhaustion.py, tests/support/slow_disk.py); the tests
judge their behaviour (drops counted, nothing else lost, the bag readable), this section their
thresholds:

* ``exhaustion.flood.*``: a 2-UAV graph (linear, 34 s) on a 256 KiB tmpfs that fills up, while
  ``/uav1/state`` is flooded at 5000 msg/s for 10 s. ``rate_msgs_per_s``: what the flooder reached
  (target >= 4750, 95 % of the pace); ``deadline_miss_fraction``: gaps over 1.5 control periods
  between the ground station's steps during the flood / steps (target <= 0.01);
  ``uav2_release_lateness_ms.p50`` / ``.p99``: the other UAV's packets, actual - scheduled release,
  sent during the flood (targets <= 5 ms, <= 50 ms); ``rss_growth_mib.<node>``: the most VmRSS
  during the flood minus the last sample before it, relay and ground station (target <= 16 MiB).
* ``exhaustion.slow_disk.*``: the recorder on a disk throttled to 100 KiB/s, fed ~1 MB/s for 14 s
  beside the 2-UAV graph. ``write_bytes_per_s``: the kernel's count of its writes (the throttle
  held: target <= 1.5 x 100 KiB/s); ``recorder_rss_growth_mib``: peak VmRSS minus the value when
  the throttle started (target <= 8 MiB: the 1 MiB queue, 5000 queued messages' objects, the DDS
  histories and allocator slack; an unbounded buffer would hold ~12 MiB);
  ``deadline_miss_fraction``: as above, over the slow window (target <= 0.02).

One run per figure; null in ``--quick``, and with the reason where the machine lacks root, a
tmpfs or the cgroup v1 blkio controller.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .common import claim_domain, figure, null_figure, ros_env

FLOOD_KEYS = ["exhaustion.flood.rate_msgs_per_s", "exhaustion.flood.deadline_miss_fraction",
              "exhaustion.flood.uav2_release_lateness_ms.p50", "exhaustion.flood.uav2_release_lateness_ms.p99",
              "exhaustion.flood.rss_growth_mib.delay_relay", "exhaustion.flood.rss_growth_mib.ground_station"]
SLOW_DISK_KEYS = ["exhaustion.slow_disk.write_bytes_per_s", "exhaustion.slow_disk.recorder_rss_growth_mib",
                  "exhaustion.slow_disk.deadline_miss_fraction"]
KEYS = FLOOD_KEYS + SLOW_DISK_KEYS


def _miss_fraction(bag: Path, window_ns: tuple[int, int]) -> dict[str, Any]:
    from support.exhaustion import control_steps, deadline_misses

    steps = control_steps(bag, window_ns)
    misses = deadline_misses(steps)
    return figure([misses / max(1, len(steps))], "fraction", steps=len(steps), misses=misses,
                  window_s=round((window_ns[1] - window_ns[0]) * 1e-9, 2))


def _flood(work: Path) -> dict[str, Any]:
    from support.exhaustion import RSS_NODES, exhaustion_run, uav2_lateness

    with exhaustion_run(work) as run:
        late, dropped, n, _admitted = uav2_lateness(run.judge_bag, run.flood_window_ns)
        late_ms = np.asarray(late) * 1e3
        out: dict[str, Any] = {
            "exhaustion.flood.rate_msgs_per_s": figure([run.flood_rate], "msg/s", note=run.flood_line),
            "exhaustion.flood.deadline_miss_fraction": _miss_fraction(run.judge_bag, run.flood_window_ns),
        }
        for key, q in (("p50", 50), ("p99", 99)):
            value = [float(np.percentile(late_ms, q))] if late_ms.size else []
            out[f"exhaustion.flood.uav2_release_lateness_ms.{key}"] = figure(value, "ms", packets=n, dropped=dropped)
        t0, t1 = run.flood_window_mono
        for name in RSS_NODES:
            try:
                before, most, growth = run.rss.growth_mib(name, t0, t1 + 2.0)
            except ValueError as exc:
                out[f"exhaustion.flood.rss_growth_mib.{name}"] = null_figure(str(exc), unit="MiB")
                continue
            out[f"exhaustion.flood.rss_growth_mib.{name}"] = figure([growth], "MiB", before_mib=round(before, 1),
                                                                    max_during_mib=round(most, 1))
    return out


def _slow_disk(work: Path) -> dict[str, Any]:
    from support.processes import ProcessGroup
    from support.slow_disk import slow_disk_run

    with claim_domain() as domain, ProcessGroup() as group:
        run = slow_disk_run(work, ros_env(domain), group)
    return {
        "exhaustion.slow_disk.write_bytes_per_s": figure([run.written_bytes_per_s], "B/s"),
        "exhaustion.slow_disk.recorder_rss_growth_mib": figure([(run.rss_peak_kib - run.rss_base_kib) / 1024], "MiB",
                                                               before_mib=round(run.rss_base_kib / 1024, 1)),
        "exhaustion.slow_disk.deadline_miss_fraction": _miss_fraction(run.judge_bag, run.slow_window_ns),
    }


def run(quick: bool, work: Path | None = None) -> dict[str, Any]:
    if quick:
        return {k: null_figure("not run in --quick (two graph runs of ~40 s)") for k in KEYS}
    work = work or Path(tempfile.mkdtemp(prefix="netuav-bench-exhaustion-"))
    out: dict[str, Any] = {}
    for name, keys, fn in (("flood", FLOOD_KEYS, _flood), ("slow_disk", SLOW_DISK_KEYS, _slow_disk)):
        (work / name).mkdir(parents=True, exist_ok=True)
        try:
            out.update(fn(work / name))
        except BaseException as exc:  # noqa: BLE001 - pytest.skip's exception too (no root, no blkio)
            if isinstance(exc, KeyboardInterrupt):
                raise
            out.update({k: null_figure(f"{name} run not made: {type(exc).__name__}: {exc}"[:300]) for k in keys})
    return out
