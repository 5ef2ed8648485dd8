"""Resources running out during a real run: the disk fills up and one UAV's topic is flooded.

One 2-UAV graph run serves every test here (support/exhaustion.py says how it is made). What is
checked is behaviour: the graph keeps running and exits cleanly, the bag opens with what it kept,
drops are counted where they happen, the other UAV loses nothing. How late the control steps and the
other UAV's packets are, and how much memory the flood costs, are the bench's targets on the same
run (bench/exhaustion_bench.py: ``exhaustion.flood.*``).
"""

from __future__ import annotations

import re

import pytest
from support.bags import decoded_messages
from support.exhaustion import FLOOD_RATE, FLOOD_S, ExhaustionRun, control_steps, exhaustion_run, uav2_lateness

pytestmark = [pytest.mark.needs_root]


def _level(level) -> int:
    return level if isinstance(level, int) else level[0]


@pytest.fixture(scope="module")
def exhausted(tmp_path_factory: pytest.TempPathFactory):
    with exhaustion_run(tmp_path_factory.mktemp("exhaustion")) as run:
        print(f"\nexhaustion run: {run.flood_line}")
        yield run


def test_disk_full_keeps_the_graph_running_and_the_bag(exhausted: ExhaustionRun):
    """The recorder fails once, reports it, keeps running; every node exits 0; the bag opens with what it kept."""
    from netuav_bag.rosbag2 import Rosbag2McapReader, incomplete_reason

    run = exhausted
    logs = run.out / "logs"
    assert run.returncode == 0, run.stderr[-3000:]
    assert "bag incomplete" in run.stderr and "write failed" in run.stderr, run.stderr[-2000:]
    assert "exited early" not in run.stderr
    # Each node's exit code: its <node>.exit, or the launcher's warning when the full disk took that too.
    exits = {f.stem: f.read_text().strip() for f in logs.glob("*.exit")}
    exits.update(re.findall(r"could not write (\S+)\.exit \(.*?\); exit (-?\d+)", run.stderr))
    assert exits == {name: "0" for name in ("recorder", "delay_relay", "vehicle_uav1", "vehicle_uav2",
                                            "ground_station")}, exits
    recorder_log = (logs / "recorder.log").read_text(errors="replace")
    assert recorder_log.count("stopped writing") == 1, recorder_log[-2000:]
    assert "Traceback" not in recorder_log
    bag = run.out / "bag"
    reason = incomplete_reason(bag)
    assert reason is not None and "write failed" in reason
    reader = Rosbag2McapReader(bag)
    counts: dict[str, int] = {}
    for topic, _data, _t, _p in reader.messages():
        counts[topic] = counts.get(topic, 0) + 1
    assert sum(counts.values()) > 100
    print(f"disk full: the bag kept {sum(counts.values())} messages on {len(counts)} topics "
          f"({(bag / f'{bag.name}_0.mcap').stat().st_size} bytes); {reason}")
    import yaml

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == sum(counts.values())
    meta = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert {k: v for k, v in meta.items() if v} == counts
    # The recorder's ERROR on /diagnostics, seen by the second recorder, once the disk was full.
    errors = [s for m in decoded_messages(run.judge_bag, ["/diagnostics"]) for s in m.status
              if s.hardware_id == "recorder" and _level(s.level) == 2]
    assert errors and "stopped writing" in errors[-1].message
    dropped = {kv.key: kv.value for kv in errors[-1].values}["dropped"]
    assert int(dropped) > 0


def test_flood_is_counted_and_spares_the_other_uav(exhausted: ExhaustionRun):
    """A flood of one UAV's state: drops counted on its own link, the control loop kept stepping, UAV 2 loses none."""
    run = exhausted
    rate = run.flood_rate
    assert rate > 0, run.flood_line  # the flooder ran and said how fast (its target: the bench's)
    f0, f1 = run.flood_window_ns
    # Drops counted on the relay's /diagnostics, for UAV 1's downlink only.
    link_drops: dict[tuple[str, str], int] = {}
    queue_full = held = 0
    for msg in decoded_messages(run.judge_bag, ["/diagnostics"]):
        for s in msg.status:
            if s.hardware_id in ("uav1", "uav2") and ("downlink" in s.name or "uplink" in s.name):
                values = {kv.key: kv.value for kv in s.values}
                if "dropped.rate_limit" in values:
                    key = (s.hardware_id, s.name.rsplit(" ", 1)[-1])
                    link_drops[key] = max(link_drops.get(key, 0), int(values["dropped.rate_limit"])
                                          + int(values["dropped.queue_full"]))
                    if key == ("uav1", "downlink"):
                        queue_full = max(queue_full, int(values["dropped.queue_full"]))
                        held = max(held, int(values["held"]))
    print(f"relay overload drops per link: {link_drops}; uav1 downlink: {queue_full} of them queue_full, "
          f"at most {held} held")
    # 200/s admitted over a 2.5 s downlink delay fill the 500 held packets: the tail drop is counted too.
    assert queue_full > 0 and held <= 500
    # The flood reached the relay and was counted (not all of it: the flooder's own keep-last 10 writer
    # history overwrites what the relay has not taken yet, which DDS reports to no reader).
    assert 0 < link_drops.get(("uav1", "downlink"), 0) <= rate * FLOOD_S * 1.05
    assert all(n == 0 for key, n in link_drops.items() if key != ("uav1", "downlink"))
    # The ground station kept stepping through the flood (how regularly: exhaustion.flood.deadline_miss_fraction).
    window = control_steps(run.judge_bag, (f0, f1))
    print(f"ground station during the flood: {len(window)} steps")
    assert window and (window[-1] - window[0]) * 1e-9 >= 0.5 * (f1 - f0) * 1e-9, (len(window), f0, f1)
    # UAV 2's packets during the flood: none dropped, both directions still flowing.
    late, dropped, n, admitted = uav2_lateness(run.judge_bag, run.flood_window_ns)
    print(f"uav1 downlink during the flood: {admitted} packets admitted (records), "
          f"{link_drops.get(('uav1', 'downlink'), 0)} dropped and counted, of {round(rate * FLOOD_S)} sent "
          f"(paced at {FLOOD_RATE:g} msg/s)")
    print(f"uav2 during the flood: {n} packets, {dropped} dropped, the 5 latest "
          f"{[round(x * 1e3, 1) for x in sorted(late, reverse=True)[:5]]} ms")
    assert n > 0 and dropped == 0
    assert min(late) >= 0.0  # never released before its schedule
