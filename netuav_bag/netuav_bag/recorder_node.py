"""Node ``recorder``: record netuav topics into a rosbag2 (Jazzy) MCAP bag directory.

Usage::

    ros2_run netuav_bag recorder --ros-args -p output:=BAG_DIR \\
        [-p topics:="['/a','/b']"] [-p topic_prefixes:="['uav','ground','netem','/diagnostics','/tf']"]

Parameters (declared; read-only except the topic filter; anything else is an error, exit code 2):

* ``output`` (string, required): bag directory; must not exist or be empty.
* ``topics`` (string array, default ``[]``, live): exact topic names to record
  (relative ones are the node's namespace's).
* ``topic_prefixes`` (string array, live): record every topic whose name starts
  with one of these.  Default ``['uav', 'ground', 'netem', '/diagnostics',
  '/tf']`` (every netuav topic of the recorder's namespace, relay records
  and ground diagnostics included, and the standard ``/diagnostics`` and
  ``/tf``) when ``topics`` is not given, ``[]`` when it is.
* ``chunk_size`` (int, default 786432): uncompressed bytes per MCAP chunk;
  each completed chunk is handed to the OS at once.
* ``compression`` (string, default ``zstd``): ``zstd``, ``lz4`` or ``none``.
* ``discovery_period`` (float s, default 0.25): topic polling period (wall
  time, also under ``use_sim_time``).
* ``flush_period`` (float s, default 1.0): also end the open chunk this
  often (bounds what a SIGKILL loses in time); 0 disables.
* ``qos_depth`` (int, default 1000): subscription history depth (keep last).
* ``keep_all`` (bool, default false): keep-all subscription history instead:
  nothing is dropped on the recorder's side even when it falls behind for a
  moment (a reliable publisher is back-pressured instead); docs/faults.md
  has what each loses under load.
* ``write_queue_messages`` (int, default 20000, [1, 10000000]) and
  ``write_queue_bytes`` (int, default 33554432 = 32 MiB, [1024, 2**40]):
  the bounds of the write backlog between the subscriptions and the writer
  thread (messages, and bytes of serialized payload).
* ``drain_timeout`` (float s, default 4.0, [0, 60]): how long a clean stop
  keeps writing the backlog before it counts the rest as dropped.
* ``lockstep`` (bool, default false): in a lockstep run, the first tick
  waits until every participant's topics are recorded
  (:mod:`netuav_bag.lockstep_observer`).
* ``experiment`` (string, default ``''``): a YAML file that describes the
  run (the launcher writes ``<out>/experiment.yaml``: scenario, seed, mode,
  source digest; :mod:`netuav_sim.experiment`), read at start and kept in the
  bag: metadata.yaml ``custom_data`` ``netuav.experiment`` and an MCAP
  metadata record of the same name, written first so that a killed
  recorder's bag keeps it. A file that cannot be read as a YAML mapping is a
  configuration error.

Writing happens on one writer thread (:mod:`netuav_bag.write_backlog`): the
callbacks only queue, so a slow disk never blocks the executor.  When the
backlog is full the arriving message is dropped (tail drop) and counted per
topic: ``dropped_write_backlog`` on ``/diagnostics`` (WARN while it grows),
``custom_data`` ``netuav.dropped_write_backlog`` (and ``..._topics``) in
metadata.yaml, and the final ``stopping:`` line.

The topic filter may change while recording (``ros2 param set``): the new
value is validated as at start-up (a bad one is refused with its reason and
changes nothing); newly matching topics are subscribed at once, topics that no
longer match stop being recorded (their channels stay in the bag).

A failed write (disk full, I/O error) is reported once (an ERROR log line and
ERROR on ``/diagnostics``); the recorder then stops writing and subscribing
but keeps running, and the bag keeps the messages of its complete chunks with
a metadata.yaml that names the failure (``custom_data`` ``netuav.incomplete``).
``dropped`` on /diagnostics counts the messages taken but not kept.

Topics are found by polling ``get_topic_names_and_types()`` and subscribed
raw (serialized CDR bytes are written, never deserialized).  Subscription
QoS: reliable if every publisher is, else best effort; transient local if
every publisher is, else volatile.  The channel metadata stores the
publishers' offered QoS in the rosbag2 format.  ``log_time`` is the receive
time on the node clock; ``publish_time`` the DDS source timestamp.

SIGINT / SIGTERM: take what is still queued on every subscription, stop
subscribing, finish the bag (summary, metadata.yaml), exit 0 (the stop
order of :func:`netuav_common.ros.lifecycle.stop_node`).  After a SIGKILL run
``scripts/recover_bag.sh BAG_DIR``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.subscription import Subscription

from netuav_bag.discovery_node import DiscoveredTopic, TopicDiscovery
from netuav_bag.lockstep_observer import LockstepObserver
from netuav_bag.recording import DEFAULT_TOPIC_PREFIXES, offered_qos_string
from netuav_bag.rosbag2 import DEFAULT_CHUNK_SIZE, BagWriteError, Rosbag2McapWriter
from netuav_bag.write_backlog import BacklogWriter, WriteBacklog, dropped_text
from netuav_common.errors import ConfigError
from netuav_common.param_specs import ParamSpec, defaults_of
from netuav_common.ros.lifecycle import run_node
from netuav_common.ros.lockstep import lockstep_enabled
from netuav_common.ros.qos import DATA_QOS
from netuav_common.ros_params import ROS_BUILTIN_PARAMETERS
from netuav_common.topics import DIAGNOSTICS_TOPIC
from netuav_common.validation import strict_bool
from netuav_common.yaml_files import load_yaml_file

NODE_NAME = "recorder"
DIAGNOSTICS_PERIOD_S = 1.0  # /diagnostics period, s
#: The recorder's parameters; only the topic filter changes live.
RECORDER_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("output", "", "bag directory (required; must not exist or be empty)"),
    ParamSpec("topics", [], "exact topic names to record", live=True),
    ParamSpec("topic_prefixes", list(DEFAULT_TOPIC_PREFIXES),
              "record every topic whose name starts with one of these (default [] when topics is given)", live=True),
    ParamSpec("chunk_size", DEFAULT_CHUNK_SIZE, "uncompressed bytes per MCAP chunk", 1),
    ParamSpec("compression", "zstd", "zstd | lz4 | none"),
    ParamSpec("discovery_period", 0.25, "topic polling period, s"),
    ParamSpec("flush_period", 1.0, "also end the open chunk this often, s (0: never)"),
    ParamSpec("qos_depth", 1000, "subscription history depth (keep last)", 1),
    ParamSpec("keep_all", False, "keep-all subscription history instead of keep-last qos_depth"),
    ParamSpec("write_queue_messages", 20000, "write backlog bound, messages (tail drop beyond, counted)",
              1, 10_000_000),
    ParamSpec("write_queue_bytes", 32 * 1024 * 1024,
              "write backlog bound, bytes of serialized messages (tail drop beyond, counted)", 1024, 2**40),
    ParamSpec("drain_timeout", 4.0, "a clean stop writes the backlog for at most this long, s", 0.0, 60.0),
    ParamSpec("experiment", "", "YAML file describing the run (scenario, seed, mode, source digest), kept in the "
              "bag's metadata ('': none)"),
)
PARAMETERS: dict[str, Any] = defaults_of(RECORDER_PARAMETERS)
_SPECS = {s.name: s for s in RECORDER_PARAMETERS}


def recorder_specs(given: Mapping[str, Any]) -> tuple[ParamSpec, ...]:
    """:data:`RECORDER_PARAMETERS` for the ``given`` values: ``topic_prefixes`` defaults to [] when ``topics`` is given.

    So the declared value is the effective filter (``ros2 param get`` shows what is recorded).
    """
    if "topic_prefixes" in given or not given.get("topics"):
        return RECORDER_PARAMETERS
    return tuple(replace(s, default=[]) if s.name == "topic_prefixes" else s for s in RECORDER_PARAMETERS)


@dataclass
class RecorderConfig:
    output: Path
    topics: list[str]
    topic_prefixes: list[str]
    chunk_size: int
    compression: str
    discovery_period: float
    flush_period: float
    qos_depth: int
    keep_all: bool
    write_queue_messages: int = PARAMETERS["write_queue_messages"]
    write_queue_bytes: int = PARAMETERS["write_queue_bytes"]
    drain_timeout: float = PARAMETERS["drain_timeout"]
    experiment: str | None = None  # the experiment file's text


def _string_list(name: str, value: Any) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        value = [value] if value else []
    try:
        items = list(value)
    except TypeError:
        raise ConfigError(f"parameter {name} must be a list of strings, not {value!r}") from None
    if not all(isinstance(v, str) for v in items):
        raise ConfigError(f"parameter {name} must be a list of strings, not {value!r}")
    for v in items:
        if not v or v.startswith("~"):
            raise ConfigError(f"parameter {name}: {v!r} is not a topic name (absolute, or relative to the namespace)")
    return items


def topic_filter(values: dict[str, Any]) -> tuple[list[str], list[str]]:
    """The validated (topics, topic_prefixes) of parameter values; prefixes default as documented."""
    topics = _string_list("topics", values.get("topics", []))
    if "topic_prefixes" in values:
        prefixes = _string_list("topic_prefixes", values["topic_prefixes"])
    else:
        prefixes = [] if topics else list(DEFAULT_TOPIC_PREFIXES)
    if not topics and not prefixes:
        raise ConfigError("nothing to record: topics and topic_prefixes are both empty")
    return topics, prefixes


def read_config(overrides: dict[str, Any]) -> RecorderConfig:
    """Validate the parameter overrides (name -> value) into a configuration."""
    unknown = sorted(
        n for n in overrides if n not in PARAMETERS and n not in ROS_BUILTIN_PARAMETERS
        and not n.startswith("qos_overrides.")
    )
    if unknown:
        raise ConfigError(f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(PARAMETERS)}")
    output = overrides.get("output", "")
    if not isinstance(output, str) or not output:
        raise ConfigError("parameter output (the bag directory) is required: --ros-args -p output:=BAG_DIR")
    out = Path(output)
    if out.exists():
        if not out.is_dir():
            raise ConfigError(f"output {out} exists and is not a directory")
        if any(out.iterdir()):
            raise ConfigError(f"output {out} exists and is not empty; choose a new bag directory")
    topics, prefixes = topic_filter(overrides)
    experiment = _experiment_text(overrides.get("experiment", PARAMETERS["experiment"]))

    def number(name: str, kind: type, minimum: float, strict: bool) -> Any:
        value = overrides.get(name, PARAMETERS[name])
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"parameter {name} must be a number, not {value!r}")
        if kind is int and not isinstance(value, int):
            raise ConfigError(f"parameter {name} must be an integer, not {value!r}")
        if value < minimum or (strict and value == minimum):
            raise ConfigError(f"parameter {name} must be {'>' if strict else '>='} {minimum}, not {value!r}")
        return kind(value)

    def ranged(name: str, kind: type) -> Any:
        lo, hi = _SPECS[name].bounds()
        value = number(name, kind, lo, False)
        if value > hi:
            raise ConfigError(f"parameter {name} must be <= {hi:g}, not {value!r}")
        return value

    compression = overrides.get("compression", PARAMETERS["compression"])
    if not isinstance(compression, str) or compression.lower() not in {"zstd", "lz4", "none", ""}:
        raise ConfigError(f"parameter compression must be one of zstd, lz4, none, not {compression!r}")
    return RecorderConfig(
        output=out,
        topics=topics,
        topic_prefixes=prefixes,
        chunk_size=number("chunk_size", int, 0, True),
        compression=compression.lower() or "none",
        discovery_period=number("discovery_period", float, 0.0, True),
        flush_period=number("flush_period", float, 0.0, False),
        qos_depth=number("qos_depth", int, 0, True),
        keep_all=strict_bool(overrides.get("keep_all", PARAMETERS["keep_all"]), "parameter keep_all"),
        write_queue_messages=ranged("write_queue_messages", int),
        write_queue_bytes=ranged("write_queue_bytes", int),
        drain_timeout=ranged("drain_timeout", float),
        experiment=experiment,
    )


def _experiment_text(path: Any) -> str | None:
    """The text of the experiment file at ``path`` ('' : None), checked to be a YAML mapping."""
    if not isinstance(path, str):
        raise ConfigError(f"parameter experiment must be a file path, not {path!r}")
    if not path:
        return None
    doc = load_yaml_file(path, ConfigError, "experiment file")
    if not isinstance(doc, Mapping):
        raise ConfigError(f"experiment file {path}: expected a YAML mapping, got {type(doc).__name__}")
    return Path(path).read_text(encoding="utf-8")


class Recorder:
    """The recorder's subscriptions (executor thread) and its writer thread (the bag)."""

    def __init__(self, node: Node, config: RecorderConfig) -> None:
        self.node = node
        self.config = config
        self.log = node.get_logger()
        self.writer = Rosbag2McapWriter(config.output, chunk_size=config.chunk_size, compression=config.compression,
                                        experiment=config.experiment)
        self.backlog = WriteBacklog(config.write_queue_messages, config.write_queue_bytes)
        self._reported_dropped = 0  # backlog drops as of the last /diagnostics
        self.subscriptions: dict[str, Any] = {}
        self.observer: LockstepObserver | None = None  # in a lockstep run
        self._discovery = TopicDiscovery(node, config.topics, config.topic_prefixes, config.qos_depth,
                                         config.keep_all, self._subscribe)
        self.counts: dict[str, int] = {}  # messages taken from DDS, per topic (written + dropped)
        self._stopped = False
        self.failure: str | None = None  # why writing stopped (a failed write), once it did
        use_sim_time = node.get_parameter("use_sim_time").value if node.has_parameter("use_sim_time") else False
        self._clock = node.get_clock()
        self._now_ns = (lambda: self._clock.now().nanoseconds) if use_sim_time else time.time_ns
        # On the wall clock: under use_sim_time ROS time stands still until the first /clock, and the
        # topics of a lockstep run must be subscribed before its first tick.
        self._discovery_timer = node.create_timer(config.discovery_period, self.discover,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._bag = BacklogWriter(self.writer, self.backlog, config.flush_period, self._write_failed)
        self._diagnostics = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DATA_QOS)
        self._diagnostics_timer = node.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics)
        self.discover()

    # -- discovery -------------------------------------------------------------

    def selected(self, name: str) -> bool:
        """True if the topic filter selects topic ``name``."""
        return self._discovery.selected(name)

    def discover(self) -> None:
        if self.failure is not None and self.subscriptions:
            self._unsubscribe(list(self.subscriptions))  # outside any subscription callback
        if not self._stopped and self.failure is None:
            self._discovery.poll()

    def _unsubscribe(self, names: list[str]) -> None:
        for name in names:
            self.node.destroy_subscription(self.subscriptions.pop(name))
            self._discovery.known.discard(name)  # found again if it matches again

    def retune(self, topics_and_prefixes: tuple[list[str], list[str]], _changed: set[str]) -> None:
        """A validated live change of the topic filter: stop recording what no longer matches, find the new."""
        topics, prefixes = topics_and_prefixes
        self._discovery.set_filter(topics, prefixes)
        gone = [name for name in self.subscriptions if not self._discovery.selected(name)]
        self._unsubscribe(gone)
        for name in gone:
            self.log.info(f"no longer recording {name} (topic filter changed)")
        self.discover()

    def _subscribe(self, topic: DiscoveredTopic) -> None:
        name = topic.name
        add = self.writer.add_topic
        args = (name, topic.type_name, topic.definition, topic.type_hash, offered_qos_string(topic.publishers))
        self.backlog.put_control(lambda: add(*args))  # on the writer thread, before the topic's messages
        self.counts[name] = 0
        sub = self.node.create_subscription(topic.msg_class, name, self._callback(name), topic.qos, raw=True)
        # rclpy's EventsExecutor (7.1) hands a with-info callback one (message, info) tuple instead
        # of two arguments (the other executors: two), so the callback takes the tuple and says so.
        sub._callback_type = Subscription.CallbackType.WithMessageInfo
        self.subscriptions[name] = sub
        n = len(topic.publishers)
        self.log.info(
            f"recording {name} [{topic.type_name}] ({topic.reliability}, {topic.durability}, "
            f"{n} publisher{'s' if n != 1 else ''})"
        )

    # -- messages --------------------------------------------------------------

    def _callback(self, topic: str):
        put = self.backlog.put
        now_ns = self._now_ns

        def on_message(message_and_info: tuple[bytes, dict[str, Any]]) -> None:
            if self._stopped or self.failure is not None:
                return
            data, info = message_and_info
            t = now_ns()
            put(topic, data, t, info.get("source_timestamp") or t)  # refused (counted) when the backlog is full
            self.counts[topic] += 1

        return on_message

    def drain_all(self) -> None:
        """Take whatever is still queued on every subscription (before closing)."""
        for topic, sub in self.subscriptions.items():
            if self.failure is not None:
                return
            n = 0
            try:
                with sub.handle:
                    while True:
                        taken = sub.handle.take_message(sub.msg_type, True)
                        if taken is None:
                            break
                        t = self._now_ns()
                        n += 1
                        self.backlog.put(topic, taken[0], t, taken[1].get("source_timestamp") or t)
            except Exception:
                pass
            self.counts[topic] += n

    def _write_failed(self, exc: BagWriteError) -> None:
        """(Writer thread) Report a failed write once; nothing is written from now on (the writer kept the
        complete chunks)."""
        if self.failure is not None:
            return
        self.failure = str(exc)
        self.log.error(f"{exc}; stopped writing (the graph goes on; the bag keeps what it had completed)")
        self.publish_diagnostics()

    @property
    def dropped(self) -> int:
        """Messages taken from DDS but not in the bag: after a failed write all of those, else the backlog's."""
        if self.failure is not None:
            return sum(self.counts.values()) - self.writer.kept_message_count
        return self.backlog.dropped_total

    def publish_diagnostics(self) -> None:
        """/diagnostics: messages written and flushed, topics, bytes on disk (hardware_id ``recorder``).

        ``dropped`` counts the messages taken but not kept: those the full
        write backlog refused (``dropped_write_backlog``; level WARN while
        that grows), and after a failed write everything not in the bag
        (level ERROR from then on).  ``queued`` / ``queued_bytes``: the
        backlog now.
        """
        if self._stopped:
            return
        try:
            size = self.writer.mcap_path.stat().st_size
        except OSError:
            size = 0
        failed = self.failure is not None
        backlog = self.backlog
        dropping = backlog.dropped_total > self._reported_dropped
        self._reported_dropped = backlog.dropped_total
        if failed:
            level, message = DiagnosticStatus.ERROR, f"stopped writing: {self.failure}"
        elif dropping:
            level, message = DiagnosticStatus.WARN, (f"write backlog full ({backlog.max_messages} messages / "
                                                     f"{backlog.max_bytes} bytes): dropping arriving messages")
        else:
            level, message = DiagnosticStatus.OK, "recording"
        status = DiagnosticStatus(name=self.node.get_fully_qualified_name().lstrip("/"), hardware_id="recorder",
                                  level=level, message=message)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (
            ("messages_written", self.writer.message_count), ("messages_flushed", self.writer.flushed_message_count),
            ("dropped", self.dropped), ("dropped_write_backlog", backlog.dropped_total),
            ("queued", backlog.queued_messages), ("queued_bytes", backlog.queued_bytes),
            ("topics", len(self.counts)), ("bytes", size))]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._clock.now().to_msg()
        self._diagnostics.publish(array)

    # -- shutdown --------------------------------------------------------------

    def stop(self) -> None:
        if self._stopped:
            return
        self.drain_all()
        self._stopped = True
        self._discovery_timer.cancel()
        self._diagnostics_timer.cancel()
        for sub in self.subscriptions.values():
            self.node.destroy_subscription(sub)
        if not self._bag.stop(self.config.drain_timeout):
            self.log.warning(f"stop: the write backlog was not written within drain_timeout "
                             f"{self.config.drain_timeout:g} s; the rest is counted as dropped")
        written = self.writer.topic_counts()
        total = sum(written.values()) if self.failure is None else self.writer.kept_message_count
        if self.failure is not None:
            self.log.error(f"bag incomplete: {self.failure}; {self.dropped} messages not kept")
        elif self.backlog.dropped_total:
            self.log.warning(f"{self.backlog.dropped_total} messages dropped, the write backlog full "
                             f"({dropped_text(self.backlog.dropped)})")
        self.log.info(f"bag {self.writer.bag_dir.resolve()}: {total} messages on {len(self.counts)} topics")
        for topic in sorted(self.counts):
            n_dropped = self.backlog.dropped.get(topic, 0)
            self.log.info(f"  {topic}: {written.get(topic, 0)} messages"
                          + (f" ({n_dropped} dropped: write backlog full)" if n_dropped else ""))


def start_recorder(node: Node, config: RecorderConfig) -> Recorder:
    """The recorder on ``node``; a bag directory it cannot create is a configuration error."""
    try:
        recorder = Recorder(node, config)
    except OSError as exc:
        raise ConfigError(f"output {config.output}: {exc.strerror or exc}") from exc
    if lockstep_enabled(node):  # the first tick waits until every participant's topics are recorded
        recorder.observer = LockstepObserver(node, recorder.subscriptions, recorder.selected, recorder.discover)
    what = ", ".join([*(f"topic {t}" for t in config.topics), *(f"prefix {p}" for p in config.topic_prefixes)])
    node.get_logger().info(f"recorder ready: writing {config.output.resolve()} ({what})")
    return recorder


def stop_recorder(recorder: Recorder) -> str:
    """Finish the bag; the ``stopping:`` line's summary."""
    recorder.stop()
    kept = "" if recorder.failure is None else f"; bag incomplete, {recorder.writer.kept_message_count} kept"
    dropped = recorder.backlog.dropped_total
    backlog = f"; {dropped} dropped (write backlog full)" if dropped else ""
    n = sum(recorder.counts.values()) if recorder.failure is not None else recorder.writer.message_count
    return f"{n} messages on {len(recorder.counts)} topics{kept}{backlog}"


def main(args: list[str] | None = None) -> int:
    """Console script ``recorder``."""
    return run_node(NODE_NAME, list(sys.argv if args is None else args), read_config, start_recorder,
                    stop_recorder, recorder_specs, live=Recorder.retune, rebuild=topic_filter, lockstep=True)


if __name__ == "__main__":
    sys.exit(main())
