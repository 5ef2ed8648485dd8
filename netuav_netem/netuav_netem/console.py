"""The console scripts of netuav_netem: each node's ``main``, with a stop during its start-up a clean one.

See :func:`netuav_common.console.run_main`; this module imports nothing else, so the
node's imports happen inside it.
"""

from netuav_common.console import run_main

__all__ = ["delay_relay"]


def delay_relay() -> int:
    """``ros2 run netuav_netem delay_relay``."""
    return run_main("netuav_netem.relay_node", "delay_relay")
