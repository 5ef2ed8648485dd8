"""The console scripts of netuav_vehicle: each node's ``main``, with a stop during its start-up a clean one.

See :func:`netuav_common.console.run_main`; this module imports nothing else, so the
node's imports happen inside it.
"""

from netuav_common.console import run_main

__all__ = ["vehicle", "fleet"]


def vehicle() -> int:
    """``ros2 run netuav_vehicle vehicle``."""
    return run_main("netuav_vehicle.vehicle_node", "vehicle")


def fleet() -> int:
    """``ros2 run netuav_vehicle fleet``."""
    return run_main("netuav_vehicle.fleet_node", "fleet")
