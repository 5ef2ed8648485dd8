"""Bag evaluation helpers against hand-made series."""

from __future__ import annotations

import numpy as np

from netuav_sim.bag_evaluation import failsafe_intervals, tracking_error


def _truth(flags):
    t = 100.0 + 0.1 * np.arange(len(flags))
    return np.column_stack([t, t * 0, t * 0, t * 0 + 1, np.asarray(flags, float), t * 0])


def test_failsafe_intervals_are_the_runs_of_flags():
    assert failsafe_intervals(_truth([1, 1, 0, 0, 1, 0, 1, 1, 1])) == [[0.0, 0.1], [0.4, 0.4], [0.6, 0.8]]
    assert failsafe_intervals(_truth([0, 0, 0])) == []
    assert failsafe_intervals(np.zeros((0, 6))) == []


def test_tracking_error_holds_the_reference_of_the_last_plan():
    truth = np.array([[0.0, 0, 0, 1, 0, 0], [1.0, 1, 0, 1, 0, 0], [2.0, 3, 4, 1, 0, 0]])
    reference = np.array([[0.5, 1.0, 0.0], [1.5, 0.0, 0.0]])  # (t, rx, ry)
    # The sample at t=0 precedes every plan and is left out; then |(1,0)-(1,0)| and |(3,4)-(0,0)|.
    np.testing.assert_allclose(tracking_error(truth, reference), [0.0, 5.0])


def test_a_topic_of_another_type_is_refused_in_one_line(tmp_path, capsys):
    """evaluate_bag reads /netem/records field by field: a bag where it has another type gets exit 2, one line."""
    import pytest

    from netuav_bag import msg_definitions as md
    from netuav_bag.rosbag2 import Rosbag2McapWriter
    from netuav_bag.rosbag2.qos import offered_qos_yaml
    from netuav_sim.bag_evaluation import main

    string = "std_msgs/msg/String"
    try:
        definition, digest = md.message_definition(string), md.type_hash(string)
    except (FileNotFoundError, LookupError):
        pytest.skip("no ROS 2 share dirs installed")
    bag = tmp_path / "bag"
    with Rosbag2McapWriter(bag) as w:
        w.add_topic("/netem/records", string, definition, digest, offered_qos_yaml())
        w.write("/netem/records", b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", 1)
    assert main([str(bag), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/netem/records" in err[0] and "netuav_msgs/msg/DelayRecord" in err[0], err
