"""Console-script entry of a node: a stop that comes while it is still starting is a clean stop.

A node's module imports rclpy, numpy, osqp, pybullet: 0.5-3 s in which a
SIGINT (Ctrl-C, or the launcher stopping the graph) raises KeyboardInterrupt
inside some import. Uncaught, Python prints a traceback and exits by the
signal (status -2), as if the node had failed. Stopped before it ran, the node
has nothing to save, so :func:`run_main` says so in one line and exits 0, as a
clean stop does. Once the node runs, its own signal handling takes over
(:class:`netuav_common.ros.lifecycle.StopRequest`).

This module imports nothing heavy: the console scripts' modules
(``<package>.console``) import it before the node's module.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["run_main"]


def run_main(module: str, name: str) -> int:
    """Import ``module`` and return its ``main()``; a KeyboardInterrupt before the node's handlers is a clean stop.

    Parameters
    ----------
    module : str
        The node's module, e.g. ``netuav_ground.ground_station_node``.
    name : str
        The executable's name, for the one line printed on such a stop.

    Returns
    -------
    int
        ``main()``'s exit code, or 0 when interrupted before ``main()`` set up its signal handling.
    """
    try:
        main = importlib.import_module(module).main
        return main()
    except KeyboardInterrupt:
        print(f"{name}: stopped while starting (SIGINT before the node ran; nothing to save)",
              file=sys.stderr, flush=True)
        return 0
