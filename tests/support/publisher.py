"""A separate process that publishes one message repeatedly.

Usage: python publisher.py TOPIC PKG/msg/TYPE JSON_FIELDS [RATE_HZ] [COUNT]

JSON_FIELDS maps (dotted) field names to values, e.g.
'{"uav_id": 2, "position.x": 1.5}'. Runs until COUNT messages were sent, or
until SIGINT/SIGTERM.
"""

from __future__ import annotations

import importlib
import json
import signal
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy


def load_type(name: str):
    pkg, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)


def fill(msg, fields: dict) -> None:
    for dotted, value in fields.items():
        *parents, leaf = dotted.split(".")
        target = msg
        for part in parents:
            target = getattr(target, part)
        setattr(target, leaf, value)


def main() -> int:
    topic, type_name, fields = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    rate = float(sys.argv[4]) if len(sys.argv) > 4 else 20.0
    count = int(sys.argv[5]) if len(sys.argv) > 5 else 0
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    rclpy.init()
    node = rclpy.create_node("netuav_test_publisher")
    msg_type = load_type(type_name)
    pub = node.create_publisher(msg_type, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    sent = 0
    try:
        while count == 0 or sent < count:
            msg = msg_type()
            fill(msg, fields)
            pub.publish(msg)
            sent += 1
            time.sleep(1.0 / rate)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
