"""The console scripts of netuav_ground: each node's ``main``, with a stop during its start-up a clean one.

See :func:`netuav_common.console.run_main`; this module imports nothing else, so the
node's imports happen inside it.
"""

from netuav_common.console import run_main

__all__ = ["ground_station"]


def ground_station() -> int:
    """``ros2 run netuav_ground ground_station``."""
    return run_main("netuav_ground.ground_station_node", "ground_station")
