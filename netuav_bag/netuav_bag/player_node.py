"""Node ``player``: replay a rosbag2 MCAP bag directory with the original timing.

Usage::

    ros2_run netuav_bag player BAG [--rate R] [--topics /a /b ...]
        [--remap /old:=/new ...] [--start-offset S] [--loop]
        [--wait-subscribers T] [--delay D] [--ros-args ...]

* ``BAG``: a bag directory (metadata.yaml + .mcap, or the .mcap of a
  killed recorder).
* ``--rate R`` (default 1.0): playback speed factor; a message logged ``t`` s
  after the start is published ``t / R`` s after playback starts, measured
  on a monotonic clock from the start (no drift).
* ``--topics``: play only these recorded topics (default: all).
* ``--remap /old:=/new``: publish recorded topic /old on /new (repeatable,
  several per option).
* ``--start-offset S`` (default 0): skip the first S s of the bag.
* ``--loop``: start again at the end until interrupted.
* ``--wait-subscribers T`` (default 2.0): before starting, wait up to T s
  until every output topic has a subscriber (0: don't wait).
* ``--delay D`` (default 0): a further fixed delay before the first message.
* ``--clock [HZ]``: also publish the bag's time on ``/clock``
  (rosgraph_msgs/Clock, default 40 Hz while playing, as ``ros2 bag play``), as ``ros2 bag play
  --clock`` does, so nodes started with ``use_sim_time:=true`` (e.g. a ground
  station fed a recorded run's observations) live on the recorded clock and
  the recorded stamps are fresh to them.

Each topic gets a raw publisher of its recorded type with a QoS matching the
recorded offered QoS (reliable / transient local only if every recorded
publisher was; the largest recorded depth).  Message bytes are published
as recorded.  ``--ros-args`` (node name, domain, logging) go to rclpy.

Exit code 0 at the end of the bag or on SIGINT/SIGTERM; 2 for bad options
or an unreadable bag.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Any

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from netuav_bag.playback import Pacer, parse_remaps, playback_qos, remap_topic, select_topics, split_ros_args
from netuav_bag.recording import load_message_class
from netuav_bag.rosbag2 import Rosbag2McapReader, parse_offered_qos
from netuav_common.errors import NetuavError
from netuav_common.rclpy_node import init_node_process, stop_node

NODE_NAME = "player"
CLOCK_HZ = 40.0  # what `ros2 bag play --clock` publishes at by default


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="player",
        description="Replay a rosbag2 MCAP bag directory (netuav_bag) at its recorded timing.",
        epilog="ROS arguments follow --ros-args, e.g. --ros-args -r __node:=player2.",
    )
    parser.add_argument("bag", help="bag directory")
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1.0)")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics")
    parser.add_argument(
        "--remap", nargs="+", action="extend", default=[], metavar="OLD:=NEW", help="publish topic OLD on NEW"
    )
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S", help="skip the first S s of the bag")
    parser.add_argument("-l", "--loop", action="store_true", help="play again from the start until interrupted")
    parser.add_argument(
        "--wait-subscribers",
        type=float,
        default=2.0,
        metavar="T",
        help="wait up to T s for a subscriber on every output topic (default 2.0; 0: no wait)",
    )
    parser.add_argument("--delay", type=float, default=0.0, metavar="D", help="fixed delay before playing (s)")
    parser.add_argument("--clock", type=float, nargs="?", const=CLOCK_HZ, default=0.0, metavar="HZ",
                        help=f"publish the bag time on /clock at HZ (default {CLOCK_HZ:g} Hz when given)")
    return parser


class ClockPublisher:
    """Publishes the pacer's bag time on /clock from a thread, at a fixed rate."""

    def __init__(self, node: Any, hz: float) -> None:
        self._pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self._period = 1.0 / hz
        self._pacer: Pacer | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="player_clock", daemon=True)
        self._thread.start()

    def follow(self, pacer: Pacer) -> None:
        self._pacer = pacer

    def _run(self) -> None:
        msg = Clock()
        while not self._stop.wait(self._period):
            pacer = self._pacer
            if pacer is None:
                continue
            msg.clock.sec, msg.clock.nanosec = divmod(pacer.bag_time_ns(), 1_000_000_000)
            self._pub.publish(msg)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)


def _close(clock: ClockPublisher | None, total: int, rounds: int) -> str:
    if clock is not None:
        clock.close()
    return f"played {total} messages ({rounds} pass{'es' if rounds != 1 else ''})"


def _qos(profile_text: str) -> QoSProfile:
    q = playback_qos(parse_offered_qos(profile_text))
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if q.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=q.depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local" else DurabilityPolicy.VOLATILE,
    )


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    parser = build_parser()
    own, ros_args = split_ros_args(argv[1:])
    opts = parser.parse_args(own)
    try:
        if not opts.rate > 0:
            raise ValueError(f"--rate must be > 0, not {opts.rate}")
        if opts.start_offset < 0 or opts.wait_subscribers < 0 or opts.delay < 0 or opts.clock < 0:
            raise ValueError("--start-offset, --wait-subscribers, --delay and --clock must be >= 0")
        remaps = parse_remaps(opts.remap)
        reader = Rosbag2McapReader(opts.bag)
        infos = reader.topics()
    except (ValueError, FileNotFoundError, OSError) as exc:  # BagError (a NetuavError) is a ValueError
        print(f"player: error: {exc}", file=sys.stderr)
        return exc.exit_code if isinstance(exc, NetuavError) else 2
    selected, missing = select_topics(infos, opts.topics)

    request = init_node_process([argv[0], *ros_args])

    def stop_requested() -> bool:
        return request.requested

    node = rclpy.create_node(NODE_NAME)
    log = node.get_logger()
    clock = ClockPublisher(node, opts.clock) if opts.clock > 0 else None
    total = rounds = 0
    try:
        for topic in missing:
            log.warning(f"topic {topic} is not in the bag {opts.bag}")
        publishers: dict[str, Any] = {}
        for topic in selected:
            info = infos[topic]
            try:
                msg_class = load_message_class(info.type)
            except (ImportError, AttributeError, ValueError) as exc:
                log.warning(f"not playing {topic} [{info.type}]: {exc}")
                continue
            out = remap_topic(topic, remaps)
            publishers[topic] = node.create_publisher(msg_class, out, _qos(info.qos))
            log.info(f"{topic} [{info.type}] -> {out}" if out != topic else f"{topic} [{info.type}]")
        if not publishers:
            log.error("no topic to play")
            return 2

        if opts.wait_subscribers > 0:
            deadline = time.monotonic() + opts.wait_subscribers
            while not stop_requested() and time.monotonic() < deadline:
                if all(p.get_subscription_count() > 0 for p in publishers.values()):
                    time.sleep(0.1)  # let the subscribers' side of the match settle
                    break
                time.sleep(0.02)
        end_delay = time.monotonic() + opts.delay
        while not stop_requested() and time.monotonic() < end_delay:
            time.sleep(min(0.05, max(0.0, end_delay - time.monotonic())))

        start_ns = None
        if reader.metadata:
            start_ns = (reader.metadata.get("starting_time") or {}).get("nanoseconds_since_epoch") or None
        wanted = list(publishers)
        log.info(f"playing {opts.bag}: {len(wanted)} topics at rate {opts.rate:g}")
        while not stop_requested():
            pacer = Pacer(opts.rate)
            base: int | None = None
            offset_ns = int(opts.start_offset * 1e9)
            played = 0
            try:
                for topic, data, log_ns, _pub_ns in reader.messages(wanted):
                    if base is None:
                        bag_start = int(start_ns) if start_ns else log_ns
                        base = bag_start + offset_ns
                        pacer.begin(base)
                        if clock is not None:
                            clock.follow(pacer)
                    if log_ns < base:
                        continue
                    if not pacer.wait_until_due(log_ns, stop_requested):
                        break
                    publishers[topic].publish(data if isinstance(data, bytes) else bytes(data))
                    played += 1
            except NetuavError as exc:  # a damaged record mid-bag: one line, and what was played
                log.error(f"{exc}; played {total + played} messages")
                return exc.exit_code
            total += played
            rounds += 1
            if not opts.loop or played == 0:
                break
        # Give reliable subscribers a moment to receive the last samples.
        time.sleep(0.2)
        return 0
    finally:
        # The /clock thread ends, then the node and the context.
        stop_node(node, NODE_NAME, lambda: _close(clock, total, rounds))


if __name__ == "__main__":
    sys.exit(main())
