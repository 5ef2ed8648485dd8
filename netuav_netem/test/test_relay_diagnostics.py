"""The relay's /diagnostics statuses from the core's counts: totals, overload WARN, ns-3 lateness."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus

from netuav_netem.ns3_pump import PumpStats
from netuav_netem.relay_core import LinkCounts
from netuav_netem.relay_diagnostics import link_status, relay_status


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_relay_status_sums_the_links_and_warns_on_overload() -> None:
    quiet = LinkCounts(sent=5, released=4, dropped={"loss": 1})
    flooded = LinkCounts(sent=10, released=2, held=1, discarded=1, dropped={"rate_limit": 5, "queue_full": 1})
    status = relay_status("delay_relay", [quiet, flooded], pending=1)
    assert status.level == DiagnosticStatus.WARN and status.message == "overloaded: 5 rate_limit, 1 queue_full"
    assert values(status) == {"queue_depth": "1", "released": "6", "dropped": "7", "dropped.rate_limit": "5",
                              "dropped.queue_full": "1", "held_at_shutdown": "1"}
    ok = relay_status("delay_relay", [quiet], pending=0)
    assert ok.level == DiagnosticStatus.OK and ok.message == "ok"


def test_relay_status_reports_ns3_lagging_behind() -> None:
    stats = PumpStats(sent=200, delivered=100, late=2, lost=3, max_lag_s=0.0125)
    status = relay_status("r", [], pending=0, ns3=stats, ns3_time_s=12.5)
    assert status.level == DiagnosticStatus.WARN  # 2 % late > 1 %
    assert status.message == "ns-3 not keeping real time: 2 of 100 deliveries late"
    v = values(status)
    assert (v["ns3.late_fraction"], v["ns3.max_lag_ms"], v["ns3.time_s"]) == ("0.0200", "12.500", "12.500")


def test_link_status_names_the_link_and_its_delays() -> None:
    counts = LinkCounts(sent=3, released=2, held=1, delay_sum_s=1.5, last_delay_s=0.5)
    status = link_status("r", 2, "uplink", "/ground/uav2/control", "/uav2/control", counts)
    assert (status.name, status.hardware_id, status.level) == ("r: uav2 uplink", "uav2", DiagnosticStatus.OK)
    assert status.message == "/ground/uav2/control -> /uav2/control"
    assert values(status) == {"released": "2", "dropped": "0", "dropped.rate_limit": "0", "dropped.queue_full": "0",
                              "held": "1", "mean_delay_s": "0.7500", "last_delay_s": "0.5000"}
