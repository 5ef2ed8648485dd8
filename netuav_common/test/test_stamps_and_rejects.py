"""Stamp conversion against hand-worked values; the per-reason rate limit of RejectLog."""

from types import SimpleNamespace

import pytest

from netuav_common.reject_log import RejectLog
from netuav_common.stamps import seconds_to_ns, set_stamp, stamp_seconds


def test_stamp_round_trip_and_negative_time():
    stamp = set_stamp(SimpleNamespace(sec=0, nanosec=0), 1_500_000_001)
    assert (stamp.sec, stamp.nanosec) == (1, 500_000_001)
    assert stamp_seconds(stamp) == pytest.approx(1.500000001, abs=1e-12)
    before_epoch = set_stamp(SimpleNamespace(sec=0, nanosec=0), -1)  # floor division, as rclpy's Time
    assert (before_epoch.sec, before_epoch.nanosec) == (-1, 999_999_999)
    assert seconds_to_ns(2.25) == 2_250_000_000
    with pytest.raises(ValueError, match="finite"):
        seconds_to_ns(float("nan"))


def test_reject_log_throttles_each_reason_on_its_own():
    warnings = []
    log = RejectLog(warnings.append, period_s=5.0)
    for t in (0.0, 1.0, 4.9):
        log.reject("stale", t, lambda: "stale")
    log.reject("invalid", 1.0, lambda: "invalid")  # not hidden by the frequent reason
    log.reject("stale", 5.0, lambda: "stale again")
    assert warnings == ["stale", "invalid", "stale again"]
    assert log.counts == {"stale": 4, "invalid": 1}
    assert log.total(excluding=("invalid",)) == 4
    assert log.nonzero() == {"invalid": 1, "stale": 4}
