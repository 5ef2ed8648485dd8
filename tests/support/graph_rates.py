"""The publishing rates a recorded 10 Hz graph run must show, for the tests that read one."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["RATE_TOPICS", "rate_problems"]

VEHICLE_TOPICS = ("/uav1/state", "/uav2/state")
GROUND_TOPIC = "/ground/uav1/control"
RATE_TOPICS = (*VEHICLE_TOPICS, GROUND_TOPIC)
RATE_HZ = 10.0
# The vehicles' timers only publish: within 0.5 Hz. The ground station's timer skips a period whose
# step (MPC, online learning) ran late, as it does when the suite's other workers share the two
# cores (8.9 Hz seen once, beside node start-ups): at least 8.5 Hz, never more than 10.5.
# How often it is late on a machine of its own is graph.deadline_miss_fraction's (scripts/bench.sh).
GROUND_MIN_HZ = 8.5


def rate_problems(log_times: Mapping[str, Sequence[int]], min_span_s: float) -> list[str]:
    """What is wrong with the rates in ``log_times`` (topic -> receive times, ns); empty when nothing is."""
    problems = []
    for topic in RATE_TOPICS:
        times = log_times.get(topic, ())
        span_s = (times[-1] - times[0]) * 1e-9 if len(times) > 1 else 0.0
        rate = (len(times) - 1) / span_s if span_s > 0 else 0.0
        low = GROUND_MIN_HZ if topic == GROUND_TOPIC else RATE_HZ - 0.5
        if span_s < min_span_s or not low <= rate <= RATE_HZ + 0.5:
            problems.append(f"{topic}: {len(times)} messages over {span_s:.1f} s ({rate:.2f} Hz; want "
                            f">= {min_span_s:g} s at {low:g}-{RATE_HZ + 0.5:g} Hz)")
    return problems
