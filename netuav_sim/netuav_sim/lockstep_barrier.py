"""The lockstep clock's bookkeeping, without ROS: who takes part, which phase waits for whom, what it cost.

One tick is five phases (:class:`netuav_common.lockstep.Phase`): ``STATES``
and ``APPLY`` wait for every vehicle participant, ``DOWNLINK`` and
``UPLINK`` for the relay, ``PLANS`` for the ground station. Each phase's
command lists the messages it must have received, which the previous
phase's acknowledgements named (:meth:`Barrier.expect`). A participant says
hello (``READY``) with its role and UAVs; the run starts once the relay, the
ground station and vehicles for every UAV ``1..n`` have, and every observer
(a recorder) has verified that it records each of them.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

from netuav_common.lockstep import Phase

__all__ = ["PHASES", "ROLE_GROUND", "ROLE_RELAY", "ROLE_VEHICLES", "Barrier", "Participant", "TickCost"]

# LockstepAck.ROLE_* (the numbers of the message definition; no ROS import here).
ROLE_VEHICLES, ROLE_RELAY, ROLE_GROUND, ROLE_OBSERVER = 0, 1, 2, 3
_ROLE_NAMES = {ROLE_VEHICLES: "vehicles", ROLE_RELAY: "relay", ROLE_GROUND: "ground station"}
#: The phases of a tick, in order, and the role that runs each.
PHASES = ((Phase.STATES, ROLE_VEHICLES), (Phase.DOWNLINK, ROLE_RELAY), (Phase.PLANS, ROLE_GROUND),
          (Phase.UPLINK, ROLE_RELAY), (Phase.APPLY, ROLE_VEHICLES))


@dataclass(frozen=True)
class Participant:
    """A node that said hello: its name, role and UAVs."""

    name: str
    role: int
    uav_ids: tuple[int, ...]
    readers: int = 0  # the fewest readers any of its loop writers has matched


@dataclass
class TickCost:
    """Wall time of the ticks and of the participants' work in them (the rest is the barrier's)."""

    tick_s: list[float] = field(default_factory=list)
    barrier_s: list[float] = field(default_factory=list)
    phase_work_s: dict[str, list[float]] = field(default_factory=dict)  # phase name -> its longest work per tick

    def add(self, tick_s: float, phase_work_s: dict[str, float]) -> None:
        self.tick_s.append(tick_s)
        self.barrier_s.append(max(tick_s - sum(phase_work_s.values()), 0.0))
        for phase, work in phase_work_s.items():
            self.phase_work_s.setdefault(phase, []).append(work)

    def phase_work_ms(self) -> dict[str, float]:
        """Median over ticks of each phase's longest work, ms: where a tick's time goes."""
        return {phase: statistics.median(v) * 1e3 for phase, v in self.phase_work_s.items()}

    def median_barrier_ms(self) -> float:
        return statistics.median(self.barrier_s) * 1e3 if self.barrier_s else float("nan")


class Barrier:
    """Participants, the phase in progress and the acknowledgements it still waits for.

    Parameters
    ----------
    n_uav : int
        UAVs 1..n must each be run by one vehicle participant.
    """

    def __init__(self, n_uav: int, observers: tuple[str, ...] = ()) -> None:
        self.n_uav = n_uav
        self.participants: dict[str, Participant] = {}
        self.observers = observers  # e.g. the recorder: tick 0 waits until each has verified every participant
        self.verified: dict[str, frozenset[str]] = {}
        self.tick = 0
        self.phase_index = -1  # -1: not started
        self._waiting: set[str] = set()
        self._ids: list[int] = []  # what the phase's acks named, in order
        self._work_s = 0.0  # the phase's longest work
        self.tick_work_s: dict[str, float] = {}  # the tick's phases so far: name -> longest work, s

    # -- hellos ----------------------------------------------------------------------
    def hello(self, name: str, role: int, uav_ids: tuple[int, ...], readers: int = 1) -> None:
        """A participant is up (a later hello updates its matched readers)."""
        if role not in _ROLE_NAMES:
            raise ValueError(f"{name}: unknown lockstep role {role}")
        self.participants[name] = Participant(name, role, tuple(uav_ids), int(readers))

    @property
    def readers_needed(self) -> int:
        """What every loop writer must have matched: the next node on the loop, and every observer."""
        return 1 + len(self.observers)

    def observed(self, observer: str, verified: list[str]) -> None:
        """An observer's hello: the participants whose topics it has matched."""
        if observer in self.observers:
            self.verified[observer] = frozenset(verified)

    def missing(self) -> str | None:
        """Who has not said hello yet (or is not yet observed), or None when the run can start."""
        roles = {p.role for p in self.participants.values()}
        gaps = [f"the {_ROLE_NAMES[r]}" for r in (ROLE_RELAY, ROLE_GROUND) if r not in roles]
        run = {u for p in self.participants.values() if p.role == ROLE_VEHICLES for u in p.uav_ids}
        absent = [u for u in range(1, self.n_uav + 1) if u not in run]
        if absent:
            shown = ", ".join(f"uav{u}" for u in absent[:5]) + (f" and {len(absent) - 5} more" if len(absent) > 5
                                                                 else "")
            gaps.append(f"the vehicle(s) of {shown}")
        short = sorted(p.name for p in self.participants.values() if p.readers < self.readers_needed)
        if short:
            gaps.append(f"the readers of {', '.join(short[:3])}" + (f" and {len(short) - 3} more" if len(short) > 3
                                                                      else "")
                        + f" to match ({self.readers_needed} per loop topic)")
        for observer in self.observers:
            if observer not in self.verified:
                gaps.append(f"{observer} to record the participants")
                continue
            unseen = sorted(set(self.participants) - self.verified[observer])
            if unseen:
                gaps.append(f"{observer} to record {', '.join(unseen[:3])}"
                            + (f" and {len(unseen) - 3} more" if len(unseen) > 3 else ""))
        return " and ".join(gaps) if gaps else None

    # -- phases ----------------------------------------------------------------------
    @property
    def phase(self) -> Phase:
        return PHASES[self.phase_index][0]

    def begin(self, tick: int, phase_index: int) -> None:
        """Phase ``PHASES[phase_index]`` of ``tick`` starts: wait for every participant of its role."""
        self.tick, self.phase_index = tick, phase_index
        role = PHASES[phase_index][1]
        self._waiting = {p.name for p in self.participants.values() if p.role == role}
        self._ids = []
        self._work_s = 0.0
        if phase_index == 0:
            self.tick_work_s = {}

    def ack(self, name: str, tick: int, phase: int, uav_ids: list[int], work_s: float) -> bool:
        """An acknowledgement; True when it completes the phase in progress (others, e.g. a late one: ignored)."""
        if tick != self.tick or self.phase_index < 0 or phase != self.phase or name not in self._waiting:
            return False
        self._waiting.discard(name)
        self._ids.extend(uav_ids)
        self._work_s = max(self._work_s, work_s)
        if self._waiting:
            return False
        self.tick_work_s[self.phase.name] = self._work_s
        return True

    def expect(self) -> list[int]:
        """The messages the next phase waits for: the completed phase's acks' UAV ids (vehicles': sorted)."""
        return sorted(self._ids) if PHASES[self.phase_index][1] == ROLE_VEHICLES else list(self._ids)

    def waiting_for(self) -> list[str]:
        """The participants the phase in progress still waits for."""
        return sorted(self._waiting)
