"""DDS security: what the installed ROS 2 can and cannot do.

See docs/security.md.  In short: the ROS 2 Jazzy PyPI wheels ship a Fast DDS
(libfastrtps 2.14) built without ``-DSECURITY=ON``, so SROS2 enclaves cannot
be used: a node with ``ROS_SECURITY_ENABLE=true`` is refused (fail-closed,
in both strategies).  What protects the graph is therefore only the
discovery range (LOCALHOST by default) and the domain id, and the threat is
real: any participant on the domain can command a vehicle -- the last test
shows it.  When the middleware gains security these tests fail on purpose:
then ship the secured scenario (docs/security.md, "With a full ROS 2").
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from support.processes import REPO, ros2_run_command, ros_env

ENCLAVE = "/netuav/vehicle"
_PROBE = """
import rclpy
rclpy.init()
try:
    rclpy.create_node("secured_probe")
    print("NODE_CREATED")
except Exception as exc:
    print("NODE_REFUSED", exc)
"""


def _dummy_keystore(root) -> None:
    """An SROS2-layout enclave; the file contents are never reached (the rmw refuses first)."""
    enclave = root / "enclaves" / ENCLAVE.strip("/")
    enclave.mkdir(parents=True)
    for name in ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem",
                 "governance.p7s", "permissions.p7s"):
        (enclave / name).write_text("placeholder\n")


def test_discovery_defaults_to_localhost():
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    out = subprocess.run(["bash", "-c", f"source {REPO}/scripts/env.sh >/dev/null 2>&1; "
                                        "echo \"$ROS_AUTOMATIC_DISCOVERY_RANGE\""],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.stdout.strip().splitlines()[-1] == "LOCALHOST"
    assert ros_env(150, ROS_DOMAIN_ID="150")["ROS_AUTOMATIC_DISCOVERY_RANGE"] == os.environ.get(
        "ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def test_installed_fast_dds_has_no_security_plugins():
    venv = REPO / "ros2_ws" / ".venv" / "lib"
    libs = sorted(venv.glob("libfastrtps.so.*"))
    if not libs:
        pytest.skip("no libfastrtps in ros2_ws/.venv/lib (system ROS 2?)")
    data = libs[-1].read_bytes()
    # The builtin plugins register under these names; a -DSECURITY=ON build contains them.
    for plugin in (b"builtin.PKI-DH", b"builtin.AES-GCM-GMAC", b"builtin.Access-Permissions"):
        assert plugin not in data, f"{libs[-1].name} contains {plugin!r}: security is built in, see docs/security.md"


@pytest.mark.parametrize("strategy", ["Enforce", "Permissive"])
def test_sros2_enclave_is_refused(tmp_path, ros_domain, strategy):
    _dummy_keystore(tmp_path / "keystore")
    env = ros_env(ros_domain, ROS_SECURITY_KEYSTORE=str(tmp_path / "keystore"), ROS_SECURITY_ENABLE="true",
                  ROS_SECURITY_STRATEGY=strategy, ROS_SECURITY_ENCLAVE_OVERRIDE=ENCLAVE)
    res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60)
    text = res.stdout + res.stderr
    assert "Found security directory" in text, text  # rcl found the enclave ...
    assert "NODE_REFUSED" in text and "doesn't have the security libraries" in text, text  # ... the rmw refuses it


def test_unauthenticated_participant_can_command_a_vehicle(tmp_path, ros_domain, processes, rclpy_context):
    """The threat model, demonstrated: a bare participant on the domain drives /uav1 with its own plan."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from netuav_msgs.msg import ControlSequence, UavState

    step = REPO / "netuav_sim" / "config" / "step.yaml"
    log = tmp_path / "vehicle.log"
    vehicle = processes.start(ros2_run_command("netuav_vehicle", "vehicle", [
        "--ros-args", "--params-file", str(step), "-r", "__ns:=/uav1", "-p", "uav_id:=1"]),
        env=ros_env(ros_domain), log=log)
    node = Node("intruder", context=rclpy_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(ControlSequence, "/uav1/control", qos)
    states: list = []
    node.create_subscription(UavState, "/uav1/state", states.append, qos)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    forged = [0.9] * 20
    try:
        deadline = time.monotonic() + 60
        seq = 0
        while time.monotonic() < deadline:
            now = node.get_clock().now().nanoseconds
            msg = ControlSequence()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
            msg.header.frame_id = "world"
            msg.uav_id, msg.seq, msg.control_period = 1, seq, 0.1
            msg.inputs_x, msg.inputs_y = forged, [-x for x in forged]
            pub.publish(msg)
            seq += 1
            executor.spin_once(timeout_sec=0.1)
            if any(not s.failsafe and abs(s.applied_input[0] - 0.9) < 1e-9 for s in states[-5:]):
                break
        assert vehicle.poll() is None, log.read_text()
        taken = [s for s in states if not s.failsafe and abs(s.applied_input[0] - 0.9) < 1e-9
                 and abs(s.applied_input[1] + 0.9) < 1e-9]
        assert taken, f"the vehicle never applied the forged plan: {states[-3:] if states else 'no state'}"
    finally:
        executor.shutdown()
        node.destroy_node()
