"""The graph description: start order, namespaces, parameters; and the launch file built on it."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

from netuav_sim.graph import graph_description, join_namespace

PKG = Path(__file__).resolve().parents[1]
STEP = PKG / "config" / "step.yaml"
LAUNCH = PKG / "launch" / "graph.launch.py"


def test_start_order(tmp_path):
    """Nodes start recorder first then relay vehicles and ground station."""
    nodes = graph_description(STEP, tmp_path, n_uav=3)
    assert [n.name for n in nodes] == ["recorder", "delay_relay", "vehicle_uav1", "vehicle_uav2", "vehicle_uav3",
                                       "ground_station"]
    assert [n.namespace for n in nodes] == ["/", "/", "/uav1", "/uav2", "/uav3", "/"]
    v2 = nodes[3].ros_args()
    assert v2[:3] == ["--ros-args", "-r", "__ns:=/uav2"]
    assert ["--params-file", str(STEP.resolve())] == v2[3:5]
    assert "n_uav:=3" in v2 and "uav_id:=2" in v2
    assert nodes[0].ros_args() == ["--ros-args", "-p", f"output:={tmp_path / 'bag'}"]
    assert nodes[1].ready_log == "relaying"


def test_fleet_namespace_and_mode(tmp_path):
    """A fleet namespace moves every node and the mode targets the ground station."""
    nodes = graph_description(STEP, tmp_path, n_uav=1, mode="none", namespace="fleet_a", foxglove_port=8800)
    assert {n.name: n.namespace for n in nodes} == {
        "recorder": "/fleet_a", "foxglove_bridge": "/fleet_a", "delay_relay": "/fleet_a",
        "vehicle_uav1": "/fleet_a/uav1", "ground_station": "/fleet_a"}
    assert ("/fleet_a/ground_station:compensation", "none") in nodes[-1].overrides
    assert "port:=8800" in nodes[1].ros_args()
    root = graph_description(STEP, tmp_path, mode="online")
    assert ("ground_station:compensation", "online") in root[-1].overrides
    assert len([n for n in root if n.executable == "vehicle"]) == 2  # the scenario's n_uav


def test_namespaces_join_like_ros_names():
    assert join_namespace("/") == "/" and join_namespace("/a/", "uav1") == "/a/uav1" and join_namespace("", "x") == "/x"


def test_bad_fleet_size_is_refused(tmp_path):
    with pytest.raises(ValueError, match="n_uav"):
        graph_description(STEP, tmp_path, n_uav=0)


def test_launch_file_defines_generate_launch_description():
    tree = ast.parse(LAUNCH.read_text())
    assert "generate_launch_description" in {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}


@pytest.mark.needs_system_ros
def test_launch_file_builds_one_action_per_node():
    spec = importlib.util.spec_from_file_location("graph_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert len(module.generate_launch_description().entities) == 6


def test_the_fleet_variant_is_one_process_for_every_vehicle(tmp_path):
    """``fleet=True``: one ``netuav_vehicle fleet`` with its own options and no process-wide namespace."""
    nodes = graph_description(STEP, tmp_path, n_uav=50, namespace="/fleet_a", fleet=True)
    assert [n.executable for n in nodes] == ["recorder", "delay_relay", "fleet", "ground_station"]
    fleet = nodes[2]
    assert fleet.arguments == ("--n-uav", "50", "--namespace", "/fleet_a")
    assert fleet.namespace == "/" and not any(a.startswith("__ns") for a in fleet.ros_args())
    assert "n_uav:=50" in fleet.ros_args()
