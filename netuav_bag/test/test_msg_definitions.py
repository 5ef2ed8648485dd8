"""Tests of netuav_bag.msg_definitions against real installed share dirs."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from netuav_bag import msg_definitions as md

SEP = "=" * 80


def _ros_prefix() -> str | None:
    candidates = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    candidates += [sys.prefix, "/tmp/probe/venv"]
    for prefix in candidates:
        marker = Path(prefix, "share/ament_index/resource_index/packages/geometry_msgs")
        if marker.exists():
            return prefix
    return None


ROS_PREFIX = _ros_prefix()
pytestmark = pytest.mark.skipif(ROS_PREFIX is None, reason="no ROS 2 share dirs installed")


@pytest.fixture(autouse=True)
def ament_prefix(monkeypatch: pytest.MonkeyPatch) -> str:
    assert ROS_PREFIX is not None
    monkeypatch.setenv("AMENT_PREFIX_PATH", ROS_PREFIX)
    return ROS_PREFIX


def _make_package(prefix: Path, package: str, msgs: dict[str, str]) -> None:
    (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True, exist_ok=True)
    (prefix / "share/ament_index/resource_index/packages" / package).write_text("")
    msg_dir = prefix / "share" / package / "msg"
    msg_dir.mkdir(parents=True, exist_ok=True)
    for name, text in msgs.items():
        (msg_dir / f"{name}.msg").write_text(text)


def _sections(definition: str) -> list[str]:
    return [line[len("MSG: ") :] for line in definition.split("\n") if line.startswith("MSG: ")]


def test_find_share_dir(ament_prefix: str) -> None:
    assert md.find_share_dir("std_msgs") == Path(ament_prefix, "share", "std_msgs")
    assert md.find_share_dir("std_msgs", [ament_prefix]) == Path(ament_prefix, "share", "std_msgs")


def test_find_share_dir_first_prefix_wins(tmp_path: Path, ament_prefix: str) -> None:
    _make_package(tmp_path, "std_msgs", {})
    assert md.find_share_dir("std_msgs", [str(tmp_path), ament_prefix]) == tmp_path / "share/std_msgs"
    assert md.find_share_dir("std_msgs", [ament_prefix, str(tmp_path)]) == Path(ament_prefix, "share/std_msgs")


def test_find_share_dir_missing(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    with pytest.raises(LookupError) as err:
        md.find_share_dir("no_such_pkg_xyz", [str(tmp_path)])
    assert "no_such_pkg_xyz" in str(err.value) and str(tmp_path) in str(err.value)
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    with pytest.raises(LookupError, match="AMENT_PREFIX_PATH"):
        md.find_share_dir("std_msgs")


def test_pose_stamped_definition(ament_prefix: str) -> None:
    text = md.message_definition("geometry_msgs/msg/PoseStamped")
    share = Path(ament_prefix, "share")
    root = (share / "geometry_msgs/msg/PoseStamped.msg").read_text()
    assert text.startswith(root)
    # rosbag2 order: sorted dependencies of each file, depth first, each once
    assert _sections(text) == [
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ]
    files = {
        "geometry_msgs/Pose": "geometry_msgs/msg/Pose.msg",
        "geometry_msgs/Point": "geometry_msgs/msg/Point.msg",
        "geometry_msgs/Quaternion": "geometry_msgs/msg/Quaternion.msg",
        "std_msgs/Header": "std_msgs/msg/Header.msg",
        "builtin_interfaces/Time": "builtin_interfaces/msg/Time.msg",
    }
    expected = root
    for name in _sections(text):
        expected += "\n" + SEP + "\n" + "MSG: " + name + "\n" + (share / files[name]).read_text()
    assert text == expected


def test_short_type_name_and_cache() -> None:
    a = md.message_definition("std_msgs/msg/String")
    assert md.message_definition("std_msgs/String") == a
    assert md.message_definition("std_msgs/msg/String") is a
    assert "MSG:" not in a and "string data" in a


def test_definition_accepted_by_mcap_ros2() -> None:
    from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

    name = "geometry_msgs/msg/PoseStamped"
    text = md.message_definition(name)
    encode = serialize_dynamic(name, text)[name]
    decode = generate_dynamic(name, text)[name]
    msg = {
        "header": {"stamp": {"sec": 12, "nanosec": 34}, "frame_id": "world"},
        "pose": {
            "position": {"x": 1.0, "y": -2.5, "z": 3.25},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.70710678, "w": 0.70710678},
        },
    }
    out = decode(encode(msg))
    assert out.header.stamp.sec == 12 and out.header.stamp.nanosec == 34
    assert out.header.frame_id == "world"
    assert (out.pose.position.x, out.pose.position.y, out.pose.position.z) == (1.0, -2.5, 3.25)
    assert out.pose.orientation.w == pytest.approx(0.70710678)


def test_definition_decodes_real_rclpy_bytes() -> None:
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PoseStamped
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message

    msg = PoseStamped()
    msg.header.stamp.sec = 7
    msg.header.stamp.nanosec = 99
    msg.header.frame_id = "map"
    msg.pose.position.x = 4.5
    msg.pose.orientation.z = 1.0
    msg.pose.orientation.w = 0.0
    name = "geometry_msgs/msg/PoseStamped"
    out = generate_dynamic(name, md.message_definition(name))[name](serialize_message(msg))
    assert out.header.stamp.sec == 7 and out.header.stamp.nanosec == 99
    assert out.header.frame_id == "map"
    assert out.pose.position.x == 4.5 and out.pose.orientation.z == 1.0


def test_fake_package_resolution(tmp_path: Path, ament_prefix: str) -> None:
    _make_package(
        tmp_path,
        "fake_msgs",
        {
            "Outer": (
                "# comment line mentioning Foo bar\n"
                "uint8 MODE_A=1\n"
                "string<=8 short_name\n"
                "Header header\n"
                "Inner[] inners\n"
                "Inner[<=3] few\n"
                "fake_msgs/Leaf[4] leaves\n"
                "builtin_interfaces/Duration dt\n"
                "float64[] values\n"
            ),
            "Inner": "Leaf leaf\nint32 v 5\n",
            "Leaf": "bool ok\n",
        },
    )
    prefixes = [str(tmp_path), ament_prefix]
    text = md.message_definition("fake_msgs/msg/Outer", prefixes)
    # sorted: builtin_interfaces/Duration, fake_msgs/Inner (-> its Leaf), fake_msgs/Leaf
    # (already seen), std_msgs/Header (bare Header shorthand) -> builtin_interfaces/Time
    assert _sections(text) == [
        "builtin_interfaces/Duration",
        "fake_msgs/Inner",
        "fake_msgs/Leaf",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ]
    assert text.count("MSG: fake_msgs/Leaf") == 1
    assert text.startswith("# comment line mentioning Foo bar\n")


def test_missing_dependency_error(tmp_path: Path, ament_prefix: str) -> None:
    _make_package(tmp_path, "fake_msgs", {"Bad": "other_msgs/Nope thing\n"})
    with pytest.raises(LookupError) as err:
        md.message_definition("fake_msgs/msg/Bad", [str(tmp_path), ament_prefix])
    assert "other_msgs/Nope" in str(err.value) and str(tmp_path) in str(err.value)
    with pytest.raises(LookupError, match="fake_msgs/msg/Missing"):
        md.message_definition("fake_msgs/msg/Missing", [str(tmp_path)])
    with pytest.raises(ValueError):
        md.message_definition("not a type")


def test_type_hash(ament_prefix: str) -> None:
    h = md.type_hash("geometry_msgs/msg/PoseStamped")
    data = json.loads(Path(ament_prefix, "share/geometry_msgs/msg/PoseStamped.json").read_text())
    assert h == data["type_hashes"][0]["hash_string"]
    assert h.startswith("RIHS01_") and len(h) == len("RIHS01_") + 64
    assert md.type_hash("std_msgs/msg/String") != h
    with pytest.raises(LookupError, match="std_msgs/msg/NoSuchType"):
        md.type_hash("std_msgs/msg/NoSuchType")
