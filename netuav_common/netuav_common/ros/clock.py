"""ROS time as the nodes see it: jumps of the clock (a looping or restarted player, a gap in /clock).

The seam for simulated time: a node that must react when ROS time moves
back or skips ahead registers here, on rclpy's own jump detection.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import JumpHandle, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node

__all__ = ["CLOCK_JUMP_BACK_S", "CLOCK_JUMP_FORWARD_S", "watch_clock_jumps"]

#: A backward jump of ROS time larger than this (s) is a jump (a looping or restarted player).
CLOCK_JUMP_BACK_S = 0.001
#: A forward jump larger than this (s) is reported too (a gap in /clock); the nodes treat it as a gap.
CLOCK_JUMP_FORWARD_S = 1.0


def watch_clock_jumps(node: Node, handler: Callable[[float], str]) -> JumpHandle:
    """Call ``handler(delta_s)`` right after ROS time jumps; log the jump and what it did, once per jump.

    rclpy's own jump detection (``Clock.create_jump_callback``): under
    ``use_sim_time`` the time source calls it on the executor thread when a
    ``/clock`` message moves time back by more than :data:`CLOCK_JUMP_BACK_S`
    or forward by more than :data:`CLOCK_JUMP_FORWARD_S`.  ``handler``
    returns a short description of the reset for the log line.  Keep the
    returned handle: the callback lives as long as it does.
    """
    def post(jump: TimeJump) -> None:
        delta = jump.delta.nanoseconds * 1e-9
        way = "back" if delta < 0 else "forward"
        try:
            what = handler(delta)
        except Exception as exc:  # noqa: BLE001 - the time source must go on setting the clock
            node.get_logger().error(f"ROS time jumped {way} by {abs(delta):.3f} s; reset failed: {exc}")
            return
        node.get_logger().warning(f"ROS time jumped {way} by {abs(delta):.3f} s: {what}")

    threshold = JumpThreshold(min_forward=Duration(nanoseconds=round(CLOCK_JUMP_FORWARD_S * 1e9)),
                              min_backward=Duration(nanoseconds=-round(CLOCK_JUMP_BACK_S * 1e9)),
                              on_clock_change=False)
    return node.get_clock().create_jump_callback(threshold, post_callback=post)
