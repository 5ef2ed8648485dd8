"""Lockstep on simulated time, without ROS: the tick grid and the phases of one tick.

In lockstep (``scripts/run_graph.sh --lockstep``) the graph runs the
in-process simulator's order (:mod:`netuav_sim.simulator`) one phase at a
time, each ordered by the lockstep clock and acknowledged by the nodes that
run it (docs/lockstep.md):

1. ``STATES``: every vehicle measures at ``t_k = k T`` and publishes;
2. ``DOWNLINK``: the relay sends the states down their links and releases
   the packets due by ``t_k``;
3. ``PLANS``: the ground station takes the released observations, steps and
   publishes the plans (then learns);
4. ``UPLINK``: the relay sends the plans up and releases what is due;
5. ``APPLY``: every vehicle takes the released plans, applies ``u(t_k)``
   and steps its physics to ``t_{k+1}``.

Times are computed from the tick number as the simulator computes them
(``k * T`` in floating point), never read from a clock: a stamp that crossed
the graph as integer nanoseconds is put back on the grid with
:func:`tick_seconds`, so both engines hand the cores the same numbers.
"""

from __future__ import annotations

import enum

import numpy as np

__all__ = ["CLOCK_EPS_S", "Phase", "episode_seed", "period_ns", "tick_ns", "tick_seconds", "tick_time"]

#: A packet due exactly at a tick (zero delay, or whole periods) is released at that tick, not the
#: next: the same slack as the simulator's (``netuav_sim.simulator._CLOCK_EPS``).
CLOCK_EPS_S = 1e-9


class Phase(enum.IntEnum):
    """The phases of one tick, as ``netuav_msgs/LockstepCommand.PHASE_*`` numbers them."""

    READY = 0
    STATES = 1
    DOWNLINK = 2
    PLANS = 3
    UPLINK = 4
    APPLY = 5
    DONE = 6


def period_ns(control_period_s: float) -> int:
    """The control period in whole nanoseconds (the grid of ``/clock`` and of every stamp)."""
    ns = round(control_period_s * 1e9)
    if ns <= 0:
        raise ValueError(f"control_period must be at least 1 ns, got {control_period_s}")
    return ns


def tick_time(tick: int, control_period_s: float) -> float:
    """``t_k`` in seconds, as the in-process simulator computes it (``k * T``)."""
    return tick * control_period_s


def tick_ns(tick: int, control_period_s: float) -> int:
    """``t_k`` in nanoseconds: the stamp of everything published in tick ``k``, and ``/clock``."""
    return tick * period_ns(control_period_s)


def tick_seconds(stamp_ns: int, control_period_s: float) -> float:
    """A lockstep stamp (nanoseconds) back as the simulator's ``k * T``.

    Raises
    ------
    ValueError
        If ``stamp_ns`` is not on the tick grid: then it was not stamped in lockstep.
    """
    step = period_ns(control_period_s)
    tick, rest = divmod(int(stamp_ns), step)
    if rest:
        raise ValueError(f"stamp {stamp_ns} ns is not a tick of the {step} ns grid")
    return tick_time(tick, control_period_s)


def episode_seed(seed: int, episode: int = 0) -> int:
    """The seed of an episode's link and wind streams, as the simulator draws it (``Simulator._episode_seed``).

    A lockstep graph run is the simulator's episode 0, so its relay and
    vehicles seed their streams with it.
    """
    return int(np.random.SeedSequence([int(seed), int(episode)]).generate_state(1)[0])
