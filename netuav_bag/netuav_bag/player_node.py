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
  the recorded stamps are fresh to them. A bag of a lockstep run carries its
  own ``/clock`` (the lockstep clock's ticks): played without ``--clock``,
  that recorded ``/clock`` drives the nodes' time, tick by tick; with
  ``--clock`` it is not played (one clock only).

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
from concurrent.futures import Future as ResultFuture
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from netuav_bag.playback import Pacer, parse_remaps, playback_qos, remap_topic, select_topics, split_ros_args
from netuav_bag.recording import load_message_class
from netuav_bag.rosbag2 import Rosbag2McapReader, parse_offered_qos
from netuav_common.errors import BagError, ConfigError, NetuavError, config_errors, report, report_configuration
from netuav_common.ros.lifecycle import run_node

NODE_NAME = "player"
CLOCK_HZ = 40.0  # what `ros2 bag play --clock` publishes at by default
CLOCK_TOPIC = "/clock"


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


def _qos(profile_text: str) -> QoSProfile:
    q = playback_qos(parse_offered_qos(profile_text))
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if q.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=q.depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local" else DurabilityPolicy.VOLATILE,
    )


@dataclass(frozen=True)
class Playback:
    """What to play: the checked options and the opened bag (read before the node starts)."""

    opts: argparse.Namespace
    reader: Rosbag2McapReader
    infos: dict[str, Any]
    selected: list[str]
    missing: list[str]
    remaps: Any


def read_playback(argv: list[str]) -> tuple[Playback, list[str]]:
    """The player's options and bag from ``argv``, and the ROS arguments left for rclpy.

    Raises
    ------
    ConfigError
        For a bad option.
    BagError
        For a bag it cannot open.
    """
    own, ros_args = split_ros_args(argv[1:])
    opts = build_parser().parse_args(own)
    if not opts.rate > 0:
        raise ConfigError(f"--rate must be > 0, not {opts.rate}")
    if opts.start_offset < 0 or opts.wait_subscribers < 0 or opts.delay < 0 or opts.clock < 0:
        raise ConfigError("--start-offset, --wait-subscribers, --delay and --clock must be >= 0")
    with config_errors():
        remaps = parse_remaps(opts.remap)
    try:
        reader = Rosbag2McapReader(opts.bag)
        infos = reader.topics()
    except OSError as exc:
        raise BagError(exc.strerror or str(exc), opts.bag) from exc
    selected, missing = select_topics(infos, opts.topics)
    if opts.clock > 0:  # one clock: --clock's, not also the recorded one
        selected = [topic for topic in selected if topic != CLOCK_TOPIC]
    return Playback(opts, reader, infos, list(selected), list(missing), remaps), [argv[0], *ros_args]


class Player:
    """Plays the bag on a thread of its own; :attr:`finished` completes with the exit code at its end."""

    def __init__(self, node: Node, playback: Playback) -> None:
        self.playback = playback
        self.log = node.get_logger()
        self.finished: ResultFuture[int] = ResultFuture()
        self.total = self.rounds = 0
        self._stopping = threading.Event()
        opts = playback.opts
        for topic in playback.missing:
            self.log.warning(f"topic {topic} is not in the bag {opts.bag}")
        self.publishers: dict[str, Any] = {}
        for topic in playback.selected:
            info = playback.infos[topic]
            try:
                msg_class = load_message_class(info.type)
            except (ImportError, AttributeError, ValueError) as exc:
                self.log.warning(f"not playing {topic} [{info.type}]: {exc}")
                continue
            out = remap_topic(topic, playback.remaps)
            self.publishers[topic] = node.create_publisher(msg_class, out, _qos(info.qos))
            self.log.info(f"{topic} [{info.type}] -> {out}" if out != topic else f"{topic} [{info.type}]")
        if not self.publishers:
            raise ConfigError("no topic to play")
        self.clock = ClockPublisher(node, opts.clock) if opts.clock > 0 else None
        self._thread = threading.Thread(target=self._run, name="player", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self.finished.set_result(self._play())
        except BaseException as exc:  # noqa: BLE001 - a bug: the node stops and main re-raises it
            self.finished.set_exception(exc)

    def _wait(self, seconds: float, ready: Any = None) -> None:
        deadline = time.monotonic() + seconds
        while not self._stopping.is_set() and time.monotonic() < deadline:
            if ready is not None and ready():
                time.sleep(0.1)  # let the subscribers' side of the match settle
                return
            self._stopping.wait(min(0.02, max(0.0, deadline - time.monotonic())))

    def _play(self) -> int:
        opts, reader = self.playback.opts, self.playback.reader
        publishers = self.publishers
        if opts.wait_subscribers > 0:
            self._wait(opts.wait_subscribers, lambda: all(p.get_subscription_count() > 0 for p in publishers.values()))
        self._wait(opts.delay)
        start_ns = None
        if reader.metadata:
            start_ns = (reader.metadata.get("starting_time") or {}).get("nanoseconds_since_epoch") or None
        wanted = list(publishers)
        self.log.info(f"playing {opts.bag}: {len(wanted)} topics at rate {opts.rate:g}")
        stopping = self._stopping.is_set
        while not stopping():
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
                        if self.clock is not None:
                            self.clock.follow(pacer)
                    if log_ns < base:
                        continue
                    if not pacer.wait_until_due(log_ns, stopping):
                        break
                    publishers[topic].publish(data if isinstance(data, bytes) else bytes(data))
                    played += 1
            except NetuavError as exc:  # a damaged record mid-bag: one line, and what was played
                self.log.error(f"{exc}; played {self.total + played} messages")
                return exc.exit_code
            self.total += played
            self.rounds += 1
            if not opts.loop or played == 0:
                break
        time.sleep(0.2)  # give reliable subscribers a moment to receive the last samples
        return 0

    def close(self) -> str:
        """End the playback and the /clock thread; the ``stopping:`` line's summary."""
        self._stopping.set()
        self._thread.join()
        if self.clock is not None:
            self.clock.close()
        return f"played {self.total} messages ({self.rounds} pass{'es' if self.rounds != 1 else ''})"


def main(argv: list[str] | None = None) -> int:
    """Console script ``player``."""
    try:
        playback, ros_argv = read_playback(list(sys.argv if argv is None else argv))
    except ConfigError as exc:  # a bad option: the line every node gives for a refused configuration
        return report_configuration(NODE_NAME, exc)
    except NetuavError as exc:  # a bag it cannot open
        return report(NODE_NAME, exc)
    code = run_node(NODE_NAME, ros_argv, lambda _params: playback, Player, Player.close,
                    finished=lambda player: player.finished)
    return code


if __name__ == "__main__":
    sys.exit(main())
