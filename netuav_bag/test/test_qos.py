"""offered-QoS strings: rosbag2's YAML text and its parse."""

from __future__ import annotations

import pytest

from netuav_bag.rosbag2 import (
    QosProfile,
    offered_qos_yaml,
    parse_offered_qos,
)


def test_offered_qos_yaml_format() -> None:
    assert offered_qos_yaml() == (
        "- history: keep_last\n"
        "  depth: 10\n"
        "  reliability: reliable\n"
        "  durability: volatile\n"
        "  deadline:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  lifespan:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n"
        "    sec: 9223372036\n"
        "    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )
    parsed = parse_offered_qos(offered_qos_yaml("best_effort", "transient_local", "keep_all", 1))
    assert parsed == [QosProfile("keep_all", 1, "best_effort", "transient_local").to_dict()]
    with pytest.raises(ValueError):
        offered_qos_yaml("sometimes")


def test_offered_qos_nested_deeper_than_the_parser_is_unreadable_not_a_crash():
    """A hostile bag's QoS string nested 3000 deep: parsed as no profiles (RecursionError inside YAML)."""
    from netuav_bag.rosbag2.qos import parse_offered_qos

    assert parse_offered_qos("[" * 3000 + "]" * 3000) == []
