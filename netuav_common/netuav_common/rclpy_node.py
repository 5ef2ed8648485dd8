"""What the netuav nodes share on the rclpy side: the data QoS and one start/stop skeleton.

The one module of netuav_common that imports rclpy (the others are ROS-free).

* :func:`reliable_qos` / :data:`DATA_QOS`: every netuav data topic is
  reliable and volatile, so any publisher matches any reader; only the
  depth differs between publishers (10) and the readers' input queues.
* :func:`init_node_process`: ``rclpy.init`` without rclpy's signal handlers.
  rclpy's own SIGINT handler shuts the context down from a thread of its
  own, while a timer callback or a node's worker thread may be publishing
  (``publisher's context is invalid``); here SIGINT and SIGTERM only set a
  :class:`StopRequest` and wake the executor. It also makes the node's
  stderr one that a full disk cannot make raise.
* :func:`spin_and_stop` / :func:`stop_node`: the one stop order of every
  node (see :func:`stop_node`).
* :func:`make_node` / :func:`declare_specs` / :func:`watch_parameters`:
  declared parameters with descriptors (description, range, read-only
  unless live), no undeclared ones, and an on-set callback that validates a
  live change with the node's own configuration builder and applies it.
* :func:`run_node`: the whole ``main`` of a node whose parameters come from
  the command line and params files (exit code 2 with one line naming the
  problem, before anything runs).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import JumpHandle, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from netuav_common.log_stream import tolerate_stderr_loss
from netuav_common.param_specs import ParamSpec
from netuav_common.ros_params import ROS_BUILTIN_PARAMETERS, flat_parameters

ConfigT = TypeVar("ConfigT")
ExtraSpec = Callable[[str, Any], "ParamSpec | None"]
AdapterT = TypeVar("AdapterT")

#: Signals that stop a node.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: How often a node on the EventsExecutor checks for a stop request, s.
EVENTS_POLL_S = 0.1


def reliable_qos(depth: int) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``: the QoS of every netuav data topic.

    Parameters
    ----------
    depth : int
        History depth (publishers: 10; input queues deeper, see each node).

    Returns
    -------
    QoSProfile
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


DATA_QOS = reliable_qos(10)


class StopRequest:
    """SIGINT or SIGTERM, caught: a flag, and a wake-up for an executor waiting in rcl.

    Python runs signal handlers in the main thread between bytecodes, so a
    handler cannot wake a main thread blocked in ``rcl_wait``. The signal's
    number also goes to a wake-up pipe (:func:`signal.set_wakeup_fd`), read
    by a watcher thread that completes :attr:`future`; an executor spinning
    until that future is complete then returns. The Python-level handler
    only records the signal (it may run inside any code of the main thread,
    so it takes no lock).
    """

    def __init__(self) -> None:
        self.future: Future = Future()
        self.signum: int | None = None

    def install(self) -> StopRequest:
        """Catch :data:`STOP_SIGNALS` from now on (call from the main thread, before rclpy.init)."""
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._on_signal)
        threading.Thread(target=self._watch, args=(read_fd,), name="stop_signal", daemon=True).start()
        return self

    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.signum is None:
            self.signum = signum

    def _watch(self, read_fd: int) -> None:
        while not self.future.done():
            data = os.read(read_fd, 64)
            if not data:
                return
            for signum in data:
                if signum in STOP_SIGNALS:
                    self.request(signum)

    def request(self, signum: int = 0) -> None:
        """Ask the node to stop (what the signals do; also for a node that ends by itself)."""
        if self.signum is None:
            self.signum = signum
        if not self.future.done():
            self.future.set_result(signum)

    @property
    def requested(self) -> bool:
        """True once a stop signal arrived (or :meth:`request` was called)."""
        return self.signum is not None or self.future.done()


def init_node_process(args: Sequence[str] | None) -> StopRequest:
    """Catch SIGINT/SIGTERM, then ``rclpy.init`` without rclpy's own signal handlers.

    Also makes ``sys.stderr`` (the node's log) one that a full disk cannot make
    raise (:mod:`netuav_common.log_stream`).

    Parameters
    ----------
    args : sequence of str or None
        The process arguments (``--ros-args`` included), as for ``rclpy.init``.

    Returns
    -------
    StopRequest
        Set by the first SIGINT or SIGTERM.
    """
    tolerate_stderr_loss()
    request = StopRequest().install()
    rclpy.init(args=None if args is None else list(args), signal_handler_options=SignalHandlerOptions.NO)
    return request


def stop_node(node: Node | Sequence[Node], name: str, stop: Callable[[], str]) -> int:
    """The stop order of every netuav node, once its executor stopped spinning.

    1. cancel every timer of the node (no callback is running: the executor
       ran them on this thread);
    2. ``stop()``: the node's own part: end its worker threads and flush
       what must be kept (it may still publish and log);
    3. print the ``[name] stopping: <summary>`` line on stderr;
    4. destroy the node, then shut the context down. Nothing of the node
       publishes after that.

    There is no general wait for the readers' acknowledgements: Fast DDS
    asks for them with its periodic heartbeat (3 s), so it costs up to 3 s
    per node. A node whose last messages must arrive waits in its ``stop``
    (the relay, for its records).

    Parameters
    ----------
    node : Node or sequence of Node
        One node, or every node of a process that hosts several (the fleet).
    name : str
        Prefix of the summary line.
    stop : callable
        ``stop() -> summary``; an exception is reported, not raised.

    Returns
    -------
    int
        0, or 1 if ``stop`` raised.
    """
    code = 0
    nodes = [node] if isinstance(node, Node) else list(node)
    for each in nodes:
        for timer in list(each.timers):
            timer.cancel()
    try:
        summary = stop()
    except Exception as exc:  # noqa: BLE001 - still say so, and still release DDS
        summary, code = f"stop failed: {exc!r}", 1
    print(f"[{name}] stopping: {summary}", file=sys.stderr, flush=True)
    for each in nodes:
        each.destroy_node()
    rclpy.try_shutdown()
    return code


def spin_and_stop(node: Node | Sequence[Node], request: StopRequest, stop: Callable[[], str],
                  name: str | None = None, events_executor: bool = False) -> int:
    """Spin ``node`` (or several, on one executor) until ``request`` is set, then :func:`stop_node`.

    Also when a callback raised.

    Parameters
    ----------
    node : Node or sequence of Node
    request : StopRequest
        From :func:`init_node_process`.
    stop : callable
        ``stop() -> summary``, see :func:`stop_node`.
    name : str, optional
        Prefix of the summary line (default: the node's name).
    events_executor : bool
        Spin on rclpy's EventsExecutor (``rclpy.experimental``, C++-driven: it
        does not rebuild a wait set over every entity on each wake-up, which
        with many nodes in one process costs more than their callbacks)
        instead of the SingleThreadedExecutor.

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed.
    """
    nodes = [node] if isinstance(node, Node) else list(node)
    executor = EventsExecutor() if events_executor else SingleThreadedExecutor()
    for each in nodes:
        executor.add_node(each)
    try:
        if events_executor:
            # Its spin_until_future_complete does not return when another thread completes the
            # future; a stop is seen within one poll period instead.
            while not request.requested:
                executor.spin_once(timeout_sec=EVENTS_POLL_S)
        else:
            # Not spin_until_future_complete: Jazzy's adds a done callback to the future on every wake-up,
            # which a stop future never run grows by ~170 B per wake-up (ros2/rclpy#1371, #1374).
            request.future.add_done_callback(lambda _future: executor.wake())
            while not request.future.done() and executor.context.ok():
                executor.spin_once()
    finally:
        request.request()  # also after a callback raised: its wake-up then finds the executor still there
        for each in nodes:
            executor.remove_node(each)
        executor.shutdown(timeout_sec=0.0)
        code = stop_node(nodes, name or nodes[0].get_name(), stop)
    return code


_INT64 = (-(2**63), 2**63 - 1)
_PY_TYPES: dict[str, tuple[type, ...]] = {"bool": (bool,), "integer": (int,), "double": (float,), "string": (str,)}


def make_node(node_name: str, **kwargs: Any) -> Node:
    """A node that takes no undeclared parameter; what params files and ``-p`` give is declared as given.

    The given values are declared (untyped) so that :func:`declare_specs` can
    check their names through the public API, then re-declared with their
    descriptors.
    """
    return Node(node_name, automatically_declare_parameters_from_overrides=True, **kwargs)


def descriptor_of(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of ``spec``: description, range, read-only unless live; arrays dynamically typed."""
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=not spec.live,
                            dynamic_typing=spec.kind == "array")
    if spec.kind == "double" and (spec.lo is not None or spec.hi is not None):
        lo, hi = spec.bounds()
        d.floating_point_range = [FloatingPointRange(from_value=max(lo, -sys.float_info.max),
                                                     to_value=min(hi, sys.float_info.max), step=0.0)]
    elif spec.kind == "integer" and (spec.lo is not None or spec.hi is not None):
        d.integer_range = [IntegerRange(from_value=_INT64[0] if spec.lo is None else int(spec.lo),
                                        to_value=_INT64[1] if spec.hi is None else int(spec.hi), step=1)]
    return d


def _checked(spec: ParamSpec, value: Any) -> Any:
    value = spec.coerce(value)
    kinds = _PY_TYPES.get(spec.kind)
    if spec.kind == "bool" and not isinstance(value, bool):
        raise ValueError(f"{spec.name} must be true or false, got {value!r}")
    if kinds is not None and (not isinstance(value, kinds) or (spec.kind == "integer" and isinstance(value, bool))):
        raise ValueError(f"{spec.name} must be a{'n' if spec.kind[0] in 'ai' else ''} {spec.kind}, got {value!r}")
    if kinds is None and (isinstance(value, (str, bytes)) or not hasattr(value, "__iter__")):
        raise ValueError(f"{spec.name} must be an array, got {value!r}")
    return value


def declare_specs(node: Node, specs: Sequence[ParamSpec], extra: ExtraSpec | None = None,
                  validate: Callable[[dict[str, Any]], Any] | None = None) -> dict[str, Any]:
    """Declare every spec with its descriptor (the given value, else the default); return the flat values.

    Parameters
    ----------
    node : Node
        From :func:`make_node`.
    specs : sequence of ParamSpec
    extra : callable, optional
        ``extra(name, value) -> ParamSpec | None`` for a given name no spec
        lists (the relay's per-link keys); None: the name is unknown.
    validate : callable, optional
        The node's configuration builder, run on the values before they are
        declared, so its messages (which name the parameter and what is
        allowed) come first; a value it accepts outside a declared range is
        still refused.

    Raises
    ------
    ValueError
        Naming an unknown parameter or a value of the wrong type or range.
    """
    given = flat_parameters(node)
    known = {s.name: s for s in specs}
    unknown = []
    for name in given:
        if name not in known:
            spec = extra(name, given[name]) if extra is not None else None
            if spec is None:
                unknown.append(name)
            else:
                known[name] = spec
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(known))}")
    values = {name: _checked(spec, given[name]) if name in given else spec.default for name, spec in known.items()}
    if validate is not None:
        validate(values)
    for name, spec in known.items():
        if node.has_parameter(name):
            node.undeclare_parameter(name)
        try:
            node.declare_parameter(name, values[name], descriptor_of(spec), ignore_override=True)
        except Exception as exc:  # noqa: BLE001 - rclpy's InvalidParameterValueException and kin
            raise ValueError(f"{name}: {exc}") from exc
    return flat_parameters(node)


def watch_parameters(node: Node, build: Callable[[dict[str, Any]], ConfigT],
                     apply: Callable[[ConfigT, set[str]], None]) -> None:
    """Validate every parameter change with ``build`` on the would-be values; ``apply`` what passed.

    rclpy has already refused read-only parameters, wrong types and values
    out of a declared range; ``build`` (the node's configuration builder,
    raising ValueError/TypeError/KeyError) refuses the rest with its reason,
    and nothing changes. ``apply(config, changed_names)`` makes it take
    effect (it runs on the executor thread, like every callback).
    """

    def on_set(params: list[Parameter]) -> SetParametersResult:
        names = {p.name for p in params} - ROS_BUILTIN_PARAMETERS
        if not names:
            return SetParametersResult(successful=True)
        values = flat_parameters(node)
        for p in params:
            if p.name in names:
                values[p.name] = list(p.value) if isinstance(p.value, (tuple, list)) or hasattr(p.value, "tolist") \
                    else p.value
        try:
            config = build(values)
            apply(config, names)
        except (ValueError, TypeError, KeyError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        node.get_logger().info(f"parameters changed live: {', '.join(f'{n}={values[n]!r}' for n in sorted(names))}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def run_node(node_name: str, argv: Sequence[str], configure: Callable[[dict[str, Any]], ConfigT],
             start: Callable[[Node, ConfigT], AdapterT], stop: Callable[[AdapterT], str],
             specs: Sequence[ParamSpec] = (), extra: ExtraSpec | None = None,
             live: Callable[[AdapterT, ConfigT, set[str]], None] | None = None) -> int:
    """Run one node until SIGINT/SIGTERM; the body of a console script's ``main``.

    Parameters
    ----------
    node_name : str
        The node's name, also the prefix of its messages on stderr.
    argv : sequence of str
        The process arguments (``--ros-args`` included).
    configure : callable
        ``configure(params) -> config`` from the flat declared values;
        raises ValueError, TypeError or KeyError for a bad configuration.
    start : callable
        ``start(node, config) -> adapter``: creates the node's topics and timers;
        may raise ValueError too (exit code 2).
    stop : callable
        ``stop(adapter) -> summary``: ends the adapter's threads, flushes
        what must be kept, returns the text of the ``stopping:`` line.
    specs, extra : see :func:`declare_specs`.
    live : callable, optional
        ``live(adapter, config, changed)``: apply a validated live change
        (see :func:`watch_parameters`); None: no parameter changes live.

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed, 2 for
        a bad configuration.
    """
    request = init_node_process(argv)
    node = None
    try:
        node = make_node(node_name)  # an empty array in a params file is "not set": rclpy refuses it here
        config = configure(declare_specs(node, specs, extra, configure))
        adapter = start(node, config)  # may refuse what only it can check (a file it must read)
    except (ValueError, TypeError, KeyError) as exc:
        print(f"{node_name}: invalid configuration: {exc}", file=sys.stderr, flush=True)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        return 2
    if live is not None:
        watch_parameters(node, configure, lambda cfg, changed: live(adapter, cfg, changed))
    return spin_and_stop(node, request, lambda: stop(adapter), node_name, events_executor=True)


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
