"""A node process's life: signals, spin, the one stop order, and :func:`run_node`, every executable's ``main``.

* :func:`init_node_process`: ``rclpy.init`` without rclpy's signal handlers.
  rclpy's own SIGINT handler shuts the context down from a thread of its
  own, while a timer callback or a node's worker thread may be publishing
  (``publisher's context is invalid``); here SIGINT and SIGTERM only set a
  :class:`StopRequest` and wake the executor. It also makes the node's
  stderr one that a full disk cannot make raise.
* :func:`spin_and_stop` / :func:`stop_node`: the one stop order of every
  node (see :func:`stop_node`).
* :func:`run_node` (:func:`run_nodes` for several nodes in one process):
  the whole ``main`` of a node: parameters declared
  (:mod:`netuav_common.ros.parameters`), configured, started, spun, stopped.
  A :class:`~netuav_common.errors.ConfigError` is the user's mistake: one
  line naming it, exit code 2, before anything runs. Any other exception is
  a bug and surfaces as one (traceback, non-zero exit).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future as ResultFuture
from dataclasses import dataclass
from functools import partial
from typing import Any, TypeVar

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from netuav_common.errors import ConfigError, report_configuration
from netuav_common.log_stream import tolerate_stderr_loss
from netuav_common.ros.lockstep import with_lockstep_parameter, without_lockstep
from netuav_common.ros.parameters import ExtraSpec, Specs, declare_specs, make_node, watch_parameters

__all__ = ["EVENTS_POLL_S", "STOP_SIGNALS", "NodeInstance", "StopRequest", "init_node_process", "run_node",
           "run_nodes", "spin_and_stop", "stop_node"]

ConfigT = TypeVar("ConfigT")
AdapterT = TypeVar("AdapterT")

#: Signals that stop a node.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: How often a node on the EventsExecutor checks for a stop request, s.
EVENTS_POLL_S = 0.1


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


@dataclass(frozen=True)
class NodeInstance:
    """One node of a process: its name, namespace and node-level parameter overrides.

    ``label`` names it in a configuration error of a process hosting several
    (``fleet: invalid configuration (uav3): ...``).
    """

    name: str
    namespace: str | None = None
    overrides: tuple[Parameter, ...] = ()
    label: str | None = None


def _release(nodes: Sequence[Node]) -> None:
    """Destroy ``nodes`` and shut the context down: nodes that never ran."""
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def run_node(node_name: str, argv: Sequence[str], configure: Callable[[dict[str, Any]], ConfigT],
             start: Callable[[Node, ConfigT], AdapterT], stop: Callable[[AdapterT], str],
             specs: Specs = (), extra: ExtraSpec | None = None,
             live: Callable[[AdapterT, Any, set[str]], None] | None = None,
             rebuild: Callable[[dict[str, Any]], Any] | None = None,
             finished: Callable[[AdapterT], ResultFuture[int]] | None = None, lockstep: bool = False) -> int:
    """Run one node until SIGINT/SIGTERM (or until it finished); the body of a console script's ``main``.

    Parameters
    ----------
    node_name : str
        The node's name, also the prefix of its messages on stderr.
    argv : sequence of str
        The process arguments (``--ros-args`` included).
    configure : callable
        ``configure(params) -> config`` from the flat declared values;
        raises :class:`~netuav_common.errors.ConfigError` for a bad configuration.
    start : callable
        ``start(node, config) -> adapter``: creates the node's topics and timers;
        may raise ConfigError too (what only it can check: a file it must read).
    stop : callable
        ``stop(adapter) -> summary``: ends the adapter's threads, flushes
        what must be kept, returns the text of the ``stopping:`` line.
    specs, extra : see :func:`~netuav_common.ros.parameters.declare_specs`.
    live : callable, optional
        ``live(adapter, config, changed)``: apply a validated live change
        (see :func:`~netuav_common.ros.parameters.watch_parameters`); None:
        no parameter changes live.
    rebuild : callable, optional
        The builder of a live change's config given to ``live`` (default:
        ``configure``; the recorder's revalidates only its topic filter).
    finished : callable, optional
        For a node that ends by itself (the player): ``finished(adapter)`` is
        a future the node completes with its exit code; the node then stops
        as on a signal and exits with that code (unless ``stop`` failed).
    lockstep : bool
        The node can take part in a lockstep run: it also declares
        ``lockstep`` (:data:`~netuav_common.ros.lockstep.LOCKSTEP_PARAMETER`),
        which reaches neither ``configure`` nor ``rebuild``; ``start`` reads
        it with :func:`~netuav_common.ros.lockstep.lockstep_enabled`.

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed, 2 for
        a bad configuration, or the code ``finished`` completed with.

    Raises
    ------
    Exception
        Anything but a ConfigError out of ``configure`` or ``start``: a bug.
    """
    return run_nodes(node_name, argv, [NodeInstance(node_name)], configure, start,
                     lambda adapters: stop(adapters[0]), specs, extra, live, rebuild,
                     None if finished is None else (lambda adapters: finished(adapters[0])), lockstep)


def run_nodes(process_name: str, argv: Sequence[str], instances: Sequence[NodeInstance],
              configure: Callable[[dict[str, Any]], ConfigT], start: Callable[[Node, ConfigT], AdapterT],
              stop: Callable[[list[AdapterT]], str], specs: Specs = (), extra: ExtraSpec | None = None,
              live: Callable[[AdapterT, Any, set[str]], None] | None = None,
              rebuild: Callable[[dict[str, Any]], Any] | None = None,
              finished: Callable[[list[AdapterT]], ResultFuture[int]] | None = None, lockstep: bool = False) -> int:
    """:func:`run_node` for a process that hosts several nodes on one executor (the fleet).

    Each instance is made, configured and started in turn; a ConfigError in
    any of them stops the process before it spins (the adapters started so
    far are stopped, with ``stop``). ``stop`` and ``finished`` take every
    adapter, in the order of ``instances``; the other parameters are
    :func:`run_node`'s, applied to each node.
    """
    if lockstep:
        specs = with_lockstep_parameter(specs)
        rebuild = without_lockstep(rebuild) if rebuild is not None else None
        configure = without_lockstep(configure)
    request = init_node_process(argv)
    nodes: list[Node] = []
    adapters: list[AdapterT] = []
    instance: NodeInstance | None = None
    try:
        for instance in instances:
            # An empty array in a params file is "not set": rclpy refuses it in make_node.
            nodes.append(make_node(instance.name, namespace=instance.namespace,
                                   parameter_overrides=list(instance.overrides)))
            config = configure(declare_specs(nodes[-1], specs, extra, configure))
            adapters.append(start(nodes[-1], config))
    except ConfigError as exc:
        code = report_configuration(process_name, exc, instance.label if instance is not None else None)
        if adapters:
            stop(adapters)
        _release(nodes)
        return code
    except BaseException:  # a bug: release DDS, then let it surface with its traceback
        _release(nodes)
        raise
    if live is not None:
        for node, adapter in zip(nodes, adapters, strict=True):
            watch_parameters(node, rebuild or configure, partial(live, adapter))
    done = finished(adapters) if finished is not None else None
    if done is not None:
        done.add_done_callback(lambda _future: request.request())
    code = spin_and_stop(nodes, request, lambda: stop(adapters), process_name, events_executor=True)
    if done is not None and done.done():
        return code or done.result()  # re-raises what the node's own thread raised: a bug
    return code
