"""What the netuav nodes share on the rclpy side: the data QoS and one start/stop skeleton.

The one module of netuav_common that imports rclpy (the others are ROS-free).

* :func:`reliable_qos` / :data:`DATA_QOS`: every netuav data topic is
  reliable and volatile, so any publisher matches any reader; only the
  depth differs between publishers (10) and the readers' input queues.
* :func:`init_node_process`: ``rclpy.init`` without rclpy's signal handlers.
  rclpy's own SIGINT handler shuts the context down from a thread of its
  own, while a timer callback or a node's worker thread may be publishing
  (``publisher's context is invalid``); here SIGINT and SIGTERM only set a
  :class:`StopRequest` and wake the executor.
* :func:`spin_and_stop` / :func:`stop_node`: the one stop order of every
  node (see :func:`stop_node`).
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
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

ConfigT = TypeVar("ConfigT")
AdapterT = TypeVar("AdapterT")

#: Signals that stop a node.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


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

    Parameters
    ----------
    args : sequence of str or None
        The process arguments (``--ros-args`` included), as for ``rclpy.init``.

    Returns
    -------
    StopRequest
        Set by the first SIGINT or SIGTERM.
    """
    request = StopRequest().install()
    rclpy.init(args=None if args is None else list(args), signal_handler_options=SignalHandlerOptions.NO)
    return request


def stop_node(node: Node, name: str, stop: Callable[[], str]) -> int:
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
    node : Node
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
    for timer in list(node.timers):
        timer.cancel()
    try:
        summary = stop()
    except Exception as exc:  # noqa: BLE001 - still say so, and still release DDS
        summary, code = f"stop failed: {exc!r}", 1
    print(f"[{name}] stopping: {summary}", file=sys.stderr, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return code


def spin_and_stop(node: Node, request: StopRequest, stop: Callable[[], str], name: str | None = None) -> int:
    """Spin ``node`` until ``request`` is set, then :func:`stop_node` (also when a callback raised).

    Parameters
    ----------
    node : Node
    request : StopRequest
        From :func:`init_node_process`.
    stop : callable
        ``stop() -> summary``, see :func:`stop_node`.
    name : str, optional
        Prefix of the summary line (default: the node's name).

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin_until_future_complete(request.future)
    finally:
        request.request()  # also after a callback raised: its wake-up then finds the executor still there
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)
        code = stop_node(node, name or node.get_name(), stop)
    return code


def run_node(node_name: str, argv: Sequence[str], configure: Callable[[Node], ConfigT],
             start: Callable[[Node, ConfigT], AdapterT], stop: Callable[[AdapterT], str]) -> int:
    """Run one node until SIGINT/SIGTERM; the body of a console script's ``main``.

    Parameters
    ----------
    node_name : str
        The node's name, also the prefix of its messages on stderr.
    argv : sequence of str
        The process arguments (``--ros-args`` included).
    configure : callable
        ``configure(node) -> config``; raises ValueError, TypeError or
        KeyError for a bad configuration.
    start : callable
        ``start(node, config) -> adapter``: creates the node's topics and timers.
    stop : callable
        ``stop(adapter) -> summary``: ends the adapter's threads, flushes
        what must be kept, returns the text of the ``stopping:`` line.

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed, 2 for
        a bad configuration.
    """
    request = init_node_process(argv)
    node = Node(node_name, allow_undeclared_parameters=True, automatically_declare_parameters_from_overrides=True)
    try:
        config = configure(node)
    except (ValueError, TypeError, KeyError) as exc:
        print(f"{node_name}: invalid configuration: {exc}", file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    adapter = start(node, config)
    return spin_and_stop(node, request, lambda: stop(adapter), node_name)
