"""What the netuav nodes share on the rclpy side: the data QoS and a main skeleton.

The one module of netuav_common that imports rclpy (the others are ROS-free).

* :func:`reliable_qos` / :data:`DATA_QOS`: every netuav data topic is
  reliable and volatile, so any publisher matches any reader; only the
  depth differs between publishers (10) and the readers' input queues.
* :func:`run_node`: start a node whose parameters come from the command line
  and params files, turn them into a validated configuration (exit code 2
  with one line naming the problem, before anything runs), spin until
  SIGINT/SIGTERM, and print one ``stopping:`` summary line on stderr (the
  context is already shut down after a signal, so /rosout is gone).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

ConfigT = TypeVar("ConfigT")
AdapterT = TypeVar("AdapterT")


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


def run_node(node_name: str, argv: Sequence[str], configure: Callable[[Node], ConfigT],
             start: Callable[[Node, ConfigT], AdapterT], stop: Callable[[AdapterT], str]) -> int:
    """Run one node until shutdown; the body of a console script's ``main``.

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
        ``stop(adapter) -> summary``: stops the adapter, returns the text of
        the ``stopping:`` line.

    Returns
    -------
    int
        The exit code: 0 after a clean shutdown, 1 if ``stop`` failed, 2 for
        a bad configuration.
    """
    rclpy.init(args=list(argv))
    node = Node(node_name, allow_undeclared_parameters=True, automatically_declare_parameters_from_overrides=True)
    try:
        config = configure(node)
    except (ValueError, TypeError, KeyError) as exc:
        print(f"{node_name}: invalid configuration: {exc}", file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    adapter = start(node, config)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            summary = stop(adapter)
        except Exception as exc:  # noqa: BLE001 - still say so, and still release DDS
            summary, code = f"stop failed: {exc!r}", 1
        print(f"[{node_name}] stopping: {summary}", file=sys.stderr, flush=True)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return code
