"""Reproduce the DDS join stall: a plain rclpy publisher's publish() blocks up to ~0.33 s when a participant joins.

Not netuav code and not part of the suite: the evidence behind the "a process
joining the graph" row of docs/faults.md. One process publishes a small
reliable message every millisecond to a subscriber in a second process and
times every ``publish()``; meanwhile ``--joins`` short-lived processes start a
node each (one publisher on an unrelated topic), one every 0.5 s. It prints
how many publishes took over 10 ms and the longest ones.

Where the time goes (py-spy --native on the publisher): Fast DDS 2.14's
synchronous send path, ``RTPSWriter::send_nts`` waiting in
``pthread_mutex_lock`` for the participant's send resources while the new
participant is set up. rclpy does not release the GIL in ``publish()``, so
every Python thread of that process waits with it.

Usage: python join_stall.py [--joins N]  (localhost discovery, on a ROS_DOMAIN_ID it claims
the way the tests do, ``domains.claim_domain``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from domains import claim_domain  # tests/support, this script's directory

_SUBSCRIBER = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("join_stall_subscriber")
node.create_subscription(String, "/join_stall", lambda _m: None, 10)
rclpy.spin(node)
"""
_JOINER = """
import time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("join_stall_joiner")
node.create_publisher(String, "/join_stall_other", 10)
time.sleep(20.0)
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joins", type=int, default=24)
    args = parser.parse_args()
    with claim_domain() as domain:
        os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
        return _measure(args.joins)


def _measure(n_joins: int) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    started: list[subprocess.Popen] = []
    try:
        started.append(subprocess.Popen([sys.executable, "-c", _SUBSCRIBER]))
        rclpy.init()
        node = rclpy.create_node("join_stall_publisher")
        pub = node.create_publisher(String, "/join_stall", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        while pub.get_subscription_count() == 0:
            time.sleep(0.05)
        msg = String(data="x" * 200)
        durations: list[float] = []
        next_join = time.monotonic() + 2.0
        joins = 0
        end = next_join + 0.5 * n_joins + 3.0
        while time.monotonic() < end:
            if joins < n_joins and time.monotonic() >= next_join:
                started.append(subprocess.Popen([sys.executable, "-c", _JOINER]))
                joins += 1
                next_join += 0.5
            t = time.monotonic()
            pub.publish(msg)
            durations.append(time.monotonic() - t)
            time.sleep(0.001)
        slow = sorted(d * 1e3 for d in durations if d > 0.010)
        print(f"{len(durations)} publishes while {joins} participants joined: {len(slow)} over 10 ms, "
              f"the longest {[round(d, 1) for d in slow[-5:]]} ms")
        node.destroy_node()
        rclpy.try_shutdown()
    finally:
        for proc in started:
            proc.kill()
            proc.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
