"""The console scripts of netuav_bag: each node's ``main``, with a stop during its start-up a clean one.

See :func:`netuav_common.console.run_main`; this module imports nothing else, so the
node's imports happen inside it.
"""

from netuav_common.console import run_main

__all__ = ["recorder", "player", "foxglove_bridge"]


def recorder() -> int:
    """``ros2 run netuav_bag recorder``."""
    return run_main("netuav_bag.recorder_node", "recorder")


def player() -> int:
    """``ros2 run netuav_bag player``."""
    return run_main("netuav_bag.player_node", "player")


def foxglove_bridge() -> int:
    """``ros2 run netuav_bag foxglove_bridge``."""
    return run_main("netuav_bag.foxglove_bridge_node", "foxglove_bridge")
