"""A misbehaving node: publishes one message type on one topic as fast as it can, for a while.

Usage: python flood.py TOPIC PKG/msg/TYPE JSON_FIELDS DURATION_S [--rate HZ]

Without ``--rate``: as fast as it can; with it, paced to HZ (in batches of 50).
With ``--settle=S``: first waits until a reader matched, then S seconds more
(the graph's DDS discovery of this process is over), so the flood's effect
is measured apart from the join's (see docs/faults.md). The start line then
says when the flood began: ``flood: started on <topic> at <time_ns>``.

Reliable keep-last 10 (the fleet's data QoS).  Fields as in publisher.py
("$seq", "$now" included).  At the end prints one line on stdout:
``flood: <n> messages in <t> s (<rate> msg/s)``; the rate is what this
machine reached, measured here, not assumed.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from publisher import fill, load_type
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> int:
    argv = [a for a in sys.argv[1:] if not a.startswith(("--rate=", "--settle="))]
    rate = next((float(a.split("=", 1)[1]) for a in sys.argv[1:] if a.startswith("--rate=")), 0.0)
    settle = next((float(a.split("=", 1)[1]) for a in sys.argv[1:] if a.startswith("--settle=")), None)
    topic, type_name, fields, duration = argv[0], argv[1], json.loads(argv[2]), float(argv[3])
    rclpy.init()
    node = rclpy.create_node("netuav_flood")
    msg_type = load_type(type_name)
    pub = node.create_publisher(msg_type, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    clock = node.get_clock()
    msg = msg_type()
    dynamic = {k: v for k, v in fields.items() if v in ("$seq", "$now")}
    fill(msg, {k: v for k, v in fields.items() if k not in dynamic})
    if settle is not None:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(settle)
    print(f"flood: started on {topic} at {time.time_ns()}", flush=True)
    sent = 0
    t0 = time.monotonic()
    end = t0 + duration
    try:
        while True:
            if dynamic:
                now = clock.now().to_msg()
                fill(msg, {k: (sent if v == "$seq" else now) for k, v in dynamic.items()})
            pub.publish(msg)
            sent += 1
            if sent % 50 == 0:
                now_s = time.monotonic()
                if now_s >= end:
                    break
                if rate > 0.0 and t0 + sent / rate > now_s:
                    time.sleep(t0 + sent / rate - now_s)
    except KeyboardInterrupt:
        pass
    elapsed = time.monotonic() - t0
    print(f"flood: {sent} messages in {elapsed:.2f} s ({sent / elapsed:.0f} msg/s)", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
