"""Topic names every package agrees on (ROS-free).

Node topics are relative to the node's namespace, so ``-r __ns:=/fleet_a``
moves a whole graph; the standard topics the ROS tools expect are absolute.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DIAGNOSTICS_TOPIC", "TF_TOPIC", "GROUND_PREFIX", "TOPICS", "TopicSpec", "uav_topic"]

#: diagnostic_msgs/DiagnosticArray of every node (absolute: the aggregator and the tools read it there).
DIAGNOSTICS_TOPIC = "/diagnostics"
#: tf2_msgs/TFMessage (absolute, as tf2 listeners expect).
TF_TOPIC = "/tf"
#: What the ground side of the relay is called, relative to the fleet's namespace.
GROUND_PREFIX = "ground"


def uav_topic(pattern: str, uav_id: int) -> str:
    """``pattern`` with ``{i}`` replaced by the UAV id (``uav{i}/state`` -> ``uav2/state``)."""
    return pattern.format(i=uav_id)


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the node graph, as the interfaces reference lists it.

    ``name`` is relative to the fleet's namespace unless it starts with ``/``;
    ``uav<i>`` stands for each UAV. The nodes create their publishers and
    subscriptions themselves; ``tests/test_docs.py`` checks that every topic a
    node module names is here.
    """

    name: str
    type: str
    frame: str
    publisher: str
    subscribers: str
    qos: str
    rate: str
    what: str


_DATA = "reliable, volatile, keep last 10"

#: Every topic the nodes publish or subscribe (the player republishes a bag's topics under their recorded names).
TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec("uav<i>/state", "netuav_msgs/UavState", "world", "vehicle i", "delay_relay, recorder", _DATA,
              "10 Hz", "the state the UAV measured of itself"),
    TopicSpec("ground/uav<i>/state", "netuav_msgs/UavState", "world", "delay_relay", "ground_station, recorder",
              _DATA, "10 Hz", "the same bytes, after the downlink delay"),
    TopicSpec("ground/uav<i>/control", "netuav_msgs/ControlSequence", "world", "ground_station",
              "delay_relay, recorder", _DATA, "10 Hz", "the MPC's planned input sequence"),
    TopicSpec("uav<i>/control", "netuav_msgs/ControlSequence", "world", "delay_relay", "vehicle i, recorder",
              _DATA, "10 Hz", "the same bytes, after the uplink delay"),
    TopicSpec("uav<i>/ground_truth", "netuav_msgs/UavState", "world", "vehicle i",
              "recorder; ground_station and delay_relay only in the oracle mode and with ns-3", _DATA, "10 Hz",
              "the true state, for evaluation; never relayed"),
    TopicSpec("uav<i>/pose", "geometry_msgs/PoseStamped", "world", "vehicle i", "RViz/Foxglove, recorder", _DATA,
              "10 Hz", "the true pose"),
    TopicSpec("uav<i>/odom", "nav_msgs/Odometry", "world, child uav<i>/base_link", "vehicle i",
              "RViz/Foxglove, recorder", _DATA, "10 Hz", "pose and twist (twist in the child frame)"),
    TopicSpec(TF_TOPIC, "tf2_msgs/TFMessage", "world -> uav<i>/base_link", "every vehicle (one message per period "
              "from a fleet process)", "tf2 listeners, RViz/Foxglove, recorder", "reliable, volatile, keep last 100",
              "10 Hz per UAV", "the odometry's pose as a transform"),
    TopicSpec(f"{GROUND_PREFIX}/diagnostics", "netuav_msgs/GroundDiagnostics", "world", "ground_station",
              "recorder", _DATA, "10 Hz", "one record per control step"),
    TopicSpec(f"{GROUND_PREFIX}/uav<i>/estimated_path", "nav_msgs/Path", "world", "ground_station",
              "RViz/Foxglove, recorder", _DATA, "1 Hz", "the last 60 estimates, one per second"),
    TopicSpec(f"{GROUND_PREFIX}/reference_path", "nav_msgs/Path", "world", "ground_station",
              "RViz/Foxglove, recorder", "reliable, transient local, keep last 1", "1 Hz",
              "the reference every UAV tracks"),
    TopicSpec(f"{GROUND_PREFIX}/markers", "visualization_msgs/MarkerArray", "world", "ground_station",
              "RViz/Foxglove, recorder", _DATA, "1 Hz",
              "a sphere per UAV at its estimate (ns `estimate`) and its reference point (ns `reference`), z = 0"),
    TopicSpec("netem/records", "netuav_msgs/DelayRecord", "", "delay_relay", "recorder",
              "reliable, volatile, keep last 200", "one per packet", "what the relay did with each packet"),
    TopicSpec(DIAGNOSTICS_TOPIC, "diagnostic_msgs/DiagnosticArray", "", "every node (status name: the node's full "
              "name; `hardware_id` `uav<i>` per UAV)", "diagnostic aggregator, Foxglove, recorder", _DATA,
              "1 Hz per node", "queue depths, drops, delays, MPC status, bytes written"),
    TopicSpec("/clock", "rosgraph_msgs/Clock", "", "lockstep_clock (a lockstep run), or player (`use_sim_time` "
              "runs)", "every node under use_sim_time, recorder (lockstep)", _DATA,
              "one per tick (lockstep); 40 Hz while playing (default)", "simulated time: the tick, or the bag's clock"),
    TopicSpec("/lockstep/command", "netuav_msgs/LockstepCommand", "", "lockstep_clock",
              "every participant (vehicles, delay_relay, ground_station, recorder)", "reliable, volatile, keep all",
              "5 per tick", "run phase P of tick k, with the messages it must have received"),
    TopicSpec("/lockstep/ack", "netuav_msgs/LockstepAck", "", "every participant", "lockstep_clock, recorder",
              "reliable, volatile, keep all", "one per phase and participant",
              "a hello, or phase P of tick k done (and what it sent)"),
)
