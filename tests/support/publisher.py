"""A separate process that publishes one message repeatedly.

Usage: python publisher.py TOPIC PKG/msg/TYPE JSON_FIELDS [RATE_HZ] [COUNT]
                            [--wait-subscriber[=TIMEOUT_S]]

JSON_FIELDS maps (dotted) field names to values, e.g.
'{"uav_id": 2, "position.x": 1.5}'. Runs until COUNT messages were sent, or
until SIGINT/SIGTERM.

--wait-subscriber: before the first message, wait (up to TIMEOUT_S, default
20 s) until a subscriber matched, then 0.3 s more; exit code 3 on timeout.  After the last
message it then waits (up to 5 s) until every subscriber acknowledged it.
A DDS teardown that hangs for more than 10 s is reported on stderr and cut
short (the exit code stays that of the work).
A field value "$seq" is replaced by the message's index (0, 1, ...), and
"$now" by the node clock's time (a builtin_interfaces/Time), e.g.
'{"header.stamp": "$now"}'.
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

TEARDOWN_TIMEOUT_S = 10.0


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
    wait_subscriber: float | None = None
    argv = []
    for arg in sys.argv:
        if arg == "--wait-subscriber":
            wait_subscriber = 20.0
        elif arg.startswith("--wait-subscriber="):
            wait_subscriber = float(arg.split("=", 1)[1])
        else:
            argv.append(arg)
    topic, type_name, fields = argv[1], argv[2], json.loads(argv[3])
    rate = float(argv[4]) if len(argv) > 4 else 20.0
    count = int(argv[5]) if len(argv) > 5 else 0
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    rclpy.init()
    node = rclpy.create_node("netuav_test_publisher")
    msg_type = load_type(type_name)
    pub = node.create_publisher(msg_type, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    sent = 0
    status = 0
    try:
        if wait_subscriber is not None:
            deadline = time.monotonic() + wait_subscriber
            while pub.get_subscription_count() == 0:
                if time.monotonic() > deadline:
                    print(f"publisher: no subscriber on {topic} within {wait_subscriber} s", file=sys.stderr)
                    status = 3
                    return status
                time.sleep(0.02)
            time.sleep(0.3)
            print(f"publisher: matched on {topic}", file=sys.stderr, flush=True)
        while count == 0 or sent < count:
            msg = msg_type()
            now = node.get_clock().now().to_msg()
            fill(msg, {k: (sent if v == "$seq" else now if v == "$now" else v) for k, v in fields.items()})
            pub.publish(msg)
            sent += 1
            time.sleep(1.0 / rate)
        if wait_subscriber is not None and hasattr(pub, "wait_for_all_acked"):
            from rclpy.duration import Duration

            acked = pub.wait_for_all_acked(Duration(seconds=5))  # reliable delivery done before exiting
            print(f"publisher: sent {sent}, all acknowledged: {acked}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        pass
    except Exception:
        status = 1  # the watchdog must not turn a failure into exit code 0
        raise
    finally:
        # A rare hang in the DDS teardown must not turn into a failure of
        # the subscriber under test: it is reported and cut short.
        watchdog = threading.Timer(TEARDOWN_TIMEOUT_S, _teardown_hung, args=(status,))
        watchdog.daemon = True
        watchdog.start()
        node.destroy_node()
        rclpy.try_shutdown()
        watchdog.cancel()
        print("publisher: shut down", file=sys.stderr, flush=True)
    return status


def _teardown_hung(status: int) -> None:
    print(f"publisher: DDS teardown still running after {TEARDOWN_TIMEOUT_S} s; exiting without it",
          file=sys.stderr, flush=True)
    os._exit(status)


if __name__ == "__main__":
    sys.exit(main())
