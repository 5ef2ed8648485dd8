"""Unit tests of the ROS-free player and recorder helpers."""

from __future__ import annotations

import pytest

from netuav_bag.playback import (
    Pacer,
    parse_remap,
    parse_remaps,
    playback_qos,
    remap_topic,
    select_topics,
    split_ros_args,
)
from netuav_bag.recording import (
    PublisherQos,
    choose_subscription_qos,
    duration_from_ns,
    offered_qos_string,
    policy_name,
    topic_selected,
)
from netuav_bag.rosbag2 import INFINITE_DURATION, parse_offered_qos


def test_parse_remap():
    assert parse_remap("/a:=/b") == ("/a", "/b")
    assert parse_remaps(["/a:=/b", "/c/d:=/e"]) == {"/a": "/b", "/c/d": "/e"}
    for bad in ("/a", ":=/b", "/a:=", "a:=/b"):
        with pytest.raises(ValueError):
            parse_remap(bad)
    with pytest.raises(ValueError):
        parse_remaps(["/a:=/b", "/a:=/c"])
    assert remap_topic("/a", {"/a": "/b"}) == "/b" and remap_topic("/x", {"/a": "/b"}) == "/x"


def test_select_topics():
    assert select_topics(["/b", "/a"], None) == (["/a", "/b"], [])
    assert select_topics(["/b", "/a"], ["/a", "/z", "/a"]) == (["/a"], ["/z"])


def test_playback_qos():
    assert playback_qos([]).reliability == "reliable"
    q = playback_qos([{"reliability": "reliable", "durability": "transient_local", "history": "keep_last",
                       "depth": 5}])
    assert (q.reliability, q.durability, q.history, q.depth) == ("reliable", "transient_local", "keep_last", 5)
    q = playback_qos([{"reliability": "reliable", "durability": "volatile", "depth": 0},
                      {"reliability": "best_effort", "durability": "transient_local", "depth": 0}])
    assert (q.reliability, q.durability, q.depth) == ("best_effort", "volatile", 10)


class FakeClock:
    def __init__(self):
        self.t = 100.0
        self.sleeps = []

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.sleeps.append(dt)
        self.t += dt + 0.001  # oversleeps a little every time


def test_pacer_no_drift():
    clock = FakeClock()
    pacer = Pacer(2.0, clock=clock, sleep=clock.sleep)
    pacer.begin(1_000_000_000)
    sends = []
    for i in range(20):
        assert pacer.wait_until_due(1_000_000_000 + i * 100_000_000)
        sends.append(clock.t)
    # Due at 100 + i * 0.05; each send is late by at most one oversleep, never accumulating.
    for i, t in enumerate(sends):
        assert 100 + i * 0.05 <= t <= 100 + i * 0.05 + 0.0011
    with pytest.raises(ValueError):
        Pacer(0)
    with pytest.raises(RuntimeError):
        Pacer(1.0).due(0)


def test_pacer_stop():
    clock = FakeClock()
    pacer = Pacer(1.0, clock=clock, sleep=clock.sleep)
    pacer.begin(0)
    assert not pacer.wait_until_due(10**12, stop=lambda: len(clock.sleeps) >= 3)


def test_pacer_bag_time_runs_at_rate_from_the_base():
    clock = FakeClock()
    pacer = Pacer(2.0, clock=clock, sleep=clock.sleep)
    with pytest.raises(RuntimeError):
        pacer.bag_time_ns()
    pacer.begin(5_000_000_000)
    assert pacer.bag_time_ns() == 5_000_000_000
    clock.t += 1.5  # 1.5 s of wall time at rate 2 is 3 s of bag time
    assert abs(pacer.bag_time_ns() - 8_000_000_000) <= 1
    # It is the inverse of due(): at a message's due time the bag clock reads its log time.
    clock.t = pacer.due(9_000_000_000)
    assert abs(pacer.bag_time_ns() - 9_000_000_000) <= 1


def test_topic_selected():
    prefixes = ["/uav", "/ground", "/netem"]
    assert topic_selected("/uav1/state", [], prefixes)
    assert topic_selected("/netem/records", [], prefixes)
    assert topic_selected("/ground/diagnostics", [], prefixes)
    assert not topic_selected("/other/chatter", [], prefixes)
    assert not topic_selected("/rosout", [], prefixes)
    assert topic_selected("/other/chatter", ["/other/chatter"], [])


def test_subscription_qos_and_offered():
    rel = PublisherQos("reliable", "transient_local")
    be = PublisherQos("best_effort", "volatile")
    assert choose_subscription_qos([rel]).__dict__ == {"reliability": "reliable", "durability": "transient_local",
                                                       "depth": 1000}
    c = choose_subscription_qos([rel, be])
    assert (c.reliability, c.durability) == ("best_effort", "volatile")
    profiles = parse_offered_qos(offered_qos_string([rel, PublisherQos(history="weird", deadline_ns=1_500_000_000)]))
    assert len(profiles) == 2
    assert profiles[0]["durability"] == "transient_local"
    assert profiles[0]["deadline"] == {"sec": INFINITE_DURATION[0], "nsec": INFINITE_DURATION[1]}
    assert profiles[1]["history"] == "unknown" and profiles[1]["deadline"] == {"sec": 1, "nsec": 500_000_000}
    assert duration_from_ns(None) == INFINITE_DURATION
    assert duration_from_ns(2**63 - 1) == INFINITE_DURATION


def test_policy_name():
    class P:
        name = "BEST_EFFORT"

    assert policy_name(P()) == "best_effort"
    assert policy_name("ReliabilityPolicy.RELIABLE") == "reliable"


def test_split_ros_args():
    argv = ["bag", "--remap", "/a:=/b", "--ros-args", "-r", "__node:=p2", "--", "--loop"]
    assert split_ros_args(argv) == (["bag", "--remap", "/a:=/b", "--loop"], ["--ros-args", "-r", "__node:=p2"])
    assert split_ros_args(["bag"]) == (["bag"], [])


def test_pre_v9_integer_qos_enums_read_as_rmw_wrote_them():
    """Humble/Iron metadata holds rmw integers: reliability 1 reliable, 2 best effort; durability 1 transient local."""
    from netuav_bag.playback import playback_qos, recorded_policy

    humble = {"history": 1, "depth": 5, "reliability": 1, "durability": 1}
    assert playback_qos([humble]) == playback_qos([{"history": "keep_last", "depth": 5, "reliability": "reliable",
                                                   "durability": "transient_local"}])
    q = playback_qos([{"history": 2, "depth": 0, "reliability": 2, "durability": 2}])
    assert (q.reliability, q.durability, q.history) == ("best_effort", "volatile", "keep_all")
    assert recorded_policy({"reliability": 4}, "reliability") == "best_available"
