"""What a recorded 10 Hz graph run must show of its periodic topics, for the tests that read one."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["RATE_TOPICS", "flow_problems"]

VEHICLE_TOPICS = ("/uav1/state", "/uav2/state")
GROUND_TOPIC = "/ground/uav1/control"
RATE_TOPICS = (*VEHICLE_TOPICS, GROUND_TOPIC)
#: A topic that went quiet this long stopped: 50 of its periods, far beyond what a loaded machine
#: delays a 10 Hz timer by. How often the timers are late is the bench's
#: (graph.deadline_miss_fraction, scripts/bench.sh), not a test's.
MAX_GAP_S = 5.0


def flow_problems(log_times: Mapping[str, Sequence[int]], min_span_s: float) -> list[str]:
    """What is wrong with the flow of ``log_times`` (topic -> receive times, ns); empty when nothing is.

    Each topic must carry messages over at least ``min_span_s`` with no silence over ``MAX_GAP_S``.
    """
    problems = []
    for topic in RATE_TOPICS:
        times = sorted(log_times.get(topic, ()))
        span_s = (times[-1] - times[0]) * 1e-9 if len(times) > 1 else 0.0
        gap_s = max((b - a for a, b in zip(times, times[1:])), default=0) * 1e-9
        if span_s < min_span_s or gap_s > MAX_GAP_S:
            problems.append(f"{topic}: {len(times)} messages over {span_s:.1f} s, longest silence {gap_s:.1f} s "
                            f"(want >= {min_span_s:g} s, no silence over {MAX_GAP_S:g} s)")
    return problems
