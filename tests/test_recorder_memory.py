"""``spin_and_stop``'s default loop (SingleThreadedExecutor) keeps no state per wake-up.

rclpy's ``spin_until_future_complete`` (Jazzy) adds one done callback to the
awaited future on every wake-up (ros2/rclpy#1371); waiting for a stop future
that way grew the recorder, then on that loop, by 5.7 MiB/min in the soak
(docs/faults.md; the recorder has since moved to the EventsExecutor).  Here
a node process on ``spin_and_stop``'s default executor takes ~1,000 timer
wake-ups, then counts the callbacks its stop future holds (the list that
grew): at most the one ``spin_and_stop`` adds.  The same script with
``spin_until_future_complete`` holds one per wake-up (checked, ``OLD=1``).
"""

from __future__ import annotations

import subprocess
import sys

from support.processes import ros_env

SCRIPT = r'''
import os
import sys

from rclpy.executors import SingleThreadedExecutor

from netuav_common.ros import lifecycle as rn
from netuav_common.ros.parameters import make_node

request = rn.init_node_process(None)
node = make_node("spin_check")
ticks = [0]
held = []


def tick() -> None:
    ticks[0] += 1
    if ticks[0] == 1000:
        held.append(len(request.future._callbacks))
        request.request()


node.create_timer(0.001, tick)
if os.environ.get("OLD") == "1":  # what spin_and_stop did before: for comparison only
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.spin_until_future_complete(request.future)
    print(f"callbacks {held[0]} after {ticks[0]} wake-ups", file=sys.stderr, flush=True)
    sys.exit(0)
code = rn.spin_and_stop(node, request, lambda: f"callbacks {held[0]} after {ticks[0]} wake-ups")
sys.exit(code)
'''


def _held(ros_domain: int, **env: str) -> tuple[int, int]:
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=ros_env(ros_domain, **env), capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
    line = next(x for x in res.stderr.splitlines() if "callbacks " in x)
    words = line.split("callbacks ", 1)[1].split()
    return int(words[0]), int(words[2])


def test_spin_and_stop_keeps_one_done_callback(ros_domain):
    held, ticks = _held(ros_domain)
    assert ticks >= 1000 and held <= 1, (held, ticks)


def test_the_old_loop_kept_one_per_wake_up(ros_domain):
    """The oracle's own check: the count does grow with rclpy's spin_until_future_complete."""
    held, ticks = _held(ros_domain, OLD="1")
    assert held >= 900, (held, ticks)
