"""One direction of an emulated network link: delay + loss + scheduled cuts.

A :class:`LinkModel` turns a send time into a :class:`Transit` record that
says whether the packet arrives and when.  It does not hold packets: the
relay core (:class:`~netuav_netem.relay_core.RelayCore`) holds the delivered
ones until ``Transit.release_time_s``.

Ordering
--------
By default (``order: independent``) delays are drawn independently per
packet, so with a random delay model a later packet can arrive before an
earlier one (reordering, not FIFO). That is what the paper's setup implies:
its vehicle-side buffer compares time stamps and keeps the newest sequence
(Sec. II-B), which only matters if packets can overtake each other. With
``order: fifo`` a packet is never released before the one sent before it on
the same link (a FIFO queue): its release time is the later of its own and
the previous packet's, and its reported delay is the one it really had.

Reproducibility
---------------
:func:`link_rng` gives every (seed, UAV, direction) its own independent
stream.  Inside a link the generator is split into a delay stream and a loss
stream, and *every* packet draws its delay and its loss decision, even when
it falls into a cut window.  So changing the loss model or the cut windows of
a scenario does not change the delays drawn for the other packets (common
random numbers across scenario variants).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from netuav_common.validation import check_keys, finite_float, require_mapping

from .delay_models import DelayModel
from .delay_spec import delay_model_from_spec
from .loss_models import LossModel, NoLoss, loss_model_from_spec

__all__ = [
    "DIRECTIONS",
    "LINK_ORDERS",
    "LinkModel",
    "Transit",
    "link_from_spec",
    "link_rng",
]

#: Link directions: uplink = ground -> UAV (commands), downlink = UAV -> ground.
DIRECTIONS = ("uplink", "downlink")

# Domain tag in the SeedSequence spawn key, so link streams cannot collide
# with other users of the same seed that call SeedSequence(seed).spawn(...).
_LINK_DOMAIN = 0x6E6574  # "net"

REASON_NONE = ""
REASON_LOSS = "loss"
REASON_LINK_CUT = "link_cut"
#: The ns-3 channel lost the packet (an ns3 link has no LinkModel).
REASON_NS3_LOSS = "ns3_loss"
#: Not a link's doing: the relay stopped while it held the packet (never released).
REASON_SHUTDOWN = "shutdown"

#: Packet ordering of a link (see the module docstring).
LINK_ORDERS = ("independent", "fifo")


@dataclass(frozen=True)
class Transit:
    """Fate of one packet on one link direction.

    Attributes
    ----------
    send_time_s : float
        Time the packet was sent, seconds.
    delay_s : float
        Sampled one-way delay, seconds (>= 0).  Also filled for dropped
        packets (the delay the packet would have had), for logging.
    release_time_s : float
        ``send_time_s + delay_s``: when the packet is delivered.  Meaningful
        only if ``dropped`` is False; never schedule a dropped packet.
    dropped : bool
        True if the packet is never delivered.
    reason : str
        ``""`` if delivered, ``"loss"`` if dropped by the loss model,
        ``"link_cut"`` if sent inside a cut window (takes precedence).
    """

    send_time_s: float
    delay_s: float
    release_time_s: float
    dropped: bool
    reason: str

    @property
    def delivered(self) -> bool:
        """``not dropped``."""
        return not self.dropped


def _direction_index(direction: str) -> int:
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {list(DIRECTIONS)}, got {direction!r}")
    return DIRECTIONS.index(direction)


def _as_nonneg_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def link_rng(seed: int, uav_id: int, direction: str) -> np.random.Generator:
    """Independent, reproducible random stream for one direction of one UAV.

    Built as ``SeedSequence(seed, spawn_key=(tag, uav_id, direction_index))``:
    the same arguments always give the same stream, and different UAVs or
    directions give statistically independent streams.

    Parameters
    ----------
    seed : int
        Scenario seed, non-negative.
    uav_id : int
        UAV index, non-negative.
    direction : {"uplink", "downlink"}
        Link direction.

    Returns
    -------
    numpy.random.Generator
    """
    s = _as_nonneg_int(seed, "seed")
    u = _as_nonneg_int(uav_id, "uav_id")
    d = _direction_index(direction)
    return np.random.default_rng(np.random.SeedSequence(s, spawn_key=(_LINK_DOMAIN, u, d)))


def _parse_cut_windows(windows: Any, where: str) -> list[tuple[float, float]]:
    if not isinstance(windows, (list, tuple)):
        raise ValueError(f"{where} must be a list of [start, end] pairs, got {windows!r}")
    out: list[tuple[float, float]] = []
    for i, w in enumerate(windows):
        name = f"{where}[{i}]"
        if not isinstance(w, (list, tuple)) or len(w) != 2:
            raise ValueError(f"{name} must be a [start, end] pair, got {w!r}")
        start = finite_float(w[0], f"{name}.start")
        end_raw = w[1]
        # end = inf means "cut for the rest of the run".
        if isinstance(end_raw, (int, float)) and not isinstance(end_raw, bool) and end_raw == math.inf:
            end = math.inf
        else:
            end = finite_float(end_raw, f"{name}.end")
        if end <= start:
            raise ValueError(f"{name}.end must be > start ({start!r}), got {end!r}")
        out.append((start, end))
    return out


class LinkModel:
    """One direction of a link: delay model, loss model and cut windows.

    Parameters
    ----------
    delay : DelayModel
        One-way delay model.
    loss : LossModel, optional
        Loss model; default :class:`NoLoss`.
    cut_windows : sequence of (float, float), optional
        Half-open intervals ``[start, end)`` in seconds; a packet *sent*
        inside one is dropped with reason ``"link_cut"``.  ``end`` may be
        ``inf``.  Overlapping windows are allowed.
    rng : numpy.random.Generator or int
        Randomness for this link (typically :func:`link_rng`); an int is
        used as a seed.  Required.
    order : {"independent", "fifo"}
        Whether packets may overtake each other (see the module docstring).
    """

    def __init__(
        self,
        delay: DelayModel,
        loss: LossModel | None = None,
        cut_windows: Sequence[tuple[float, float]] = (),
        rng: np.random.Generator | int | None = None,
        order: str = "independent",
    ) -> None:
        if order not in LINK_ORDERS:
            raise ValueError(f"order must be one of {', '.join(LINK_ORDERS)}, got {order!r}")
        if not isinstance(delay, DelayModel):
            raise ValueError(f"delay must be a DelayModel, got {type(delay).__name__}")
        if loss is None:
            loss = NoLoss()
        if not isinstance(loss, LossModel):
            raise ValueError(f"loss must be a LossModel, got {type(loss).__name__}")
        if rng is None:
            raise ValueError(
                "rng is required: pass a numpy Generator (e.g. link_rng(seed, uav_id, direction)) or an int seed"
            )
        if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
            rng = np.random.default_rng(int(rng))
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy Generator or int seed, got {type(rng).__name__}")
        self.delay = delay
        self.loss = loss
        self.cut_windows = _parse_cut_windows(list(cut_windows), "cut_windows")
        # Separate streams so the loss model never shifts the delay sequence.
        self._delay_rng, self._loss_rng = rng.spawn(2)
        self.order = order
        self._last_release_s = -math.inf  # fifo: release time of the last delivered packet

    def is_cut(self, t: float) -> bool:
        """True if time ``t`` lies in a cut window ``[start, end)``."""
        return any(start <= t < end for start, end in self.cut_windows)

    def transmit(self, send_time_s: float) -> Transit:
        """Decide the fate of a packet sent at ``send_time_s``.

        Parameters
        ----------
        send_time_s : float
            Send time in seconds (finite).

        Returns
        -------
        Transit
        """
        t = finite_float(send_time_s, "send_time_s")
        # Always draw both, so cuts/loss do not shift other packets' delays.
        delay = float(self.delay.sample(t, self._delay_rng))
        lost = self.loss.drop(self._loss_rng)
        if self.is_cut(t):
            reason = REASON_LINK_CUT
        elif lost:
            reason = REASON_LOSS
        else:
            reason = REASON_NONE
        release = t + delay
        if self.order == "fifo" and reason == REASON_NONE:
            release = max(release, self._last_release_s)  # wait behind the packet before it
            delay = release - t
            self._last_release_s = release
        return Transit(
            send_time_s=t,
            delay_s=delay,
            release_time_s=release,
            dropped=reason != REASON_NONE,
            reason=reason,
        )

    def describe(self) -> dict[str, Any]:
        """JSON-able description of the delay, loss and cut windows."""
        return {
            "delay": self.delay.describe(),
            "loss": self.loss.describe(),
            "cut_windows": [[s, e] for s, e in self.cut_windows],
            "order": self.order,
        }


def link_from_spec(
    spec: Mapping[str, Any],
    seed: int,
    uav_id: int,
    direction: str,
    where: str | None = None,
    base_dir: str | Path | None = None,
) -> LinkModel:
    """Build a :class:`LinkModel` from a plain dict, with its own rng stream.

    Spec keys: ``delay`` (required, see
    :func:`~netuav_netem.delay_spec.delay_model_from_spec`), ``loss``
    (optional, see :func:`~netuav_netem.loss_models.loss_model_from_spec`;
    default no loss), ``cut_windows`` (optional, ``[[start, end], ...]``
    seconds, ``end`` may be ``.inf`` in YAML), ``order`` (optional,
    ``independent`` or ``fifo``).  Unknown keys are rejected.

    Parameters
    ----------
    spec : mapping
        Link specification.
    seed, uav_id : int
        Passed to :func:`link_rng`.
    direction : {"uplink", "downlink"}
        Passed to :func:`link_rng`.
    where : str, optional
        Location in the configuration for error messages; default
        ``"uav<uav_id>.<direction>"``.
    base_dir : str or Path, optional
        Directory for relative trace file paths.

    Raises
    ------
    ValueError
        On any invalid key or value, naming the location.
    """
    _direction_index(direction)
    w = where if where is not None else f"uav{uav_id}.{direction}"
    spec = require_mapping(spec, w)
    check_keys(spec, w, ["delay"], ["loss", "cut_windows", "order"])
    delay = delay_model_from_spec(spec["delay"], f"{w}.delay", base_dir)
    loss = loss_model_from_spec(spec.get("loss"), f"{w}.loss")
    windows = _parse_cut_windows(spec.get("cut_windows", []), f"{w}.cut_windows")
    order = spec.get("order", "independent")
    if order not in LINK_ORDERS:
        raise ValueError(f"{w}.order must be one of {', '.join(LINK_ORDERS)}, got {order!r}")
    return LinkModel(delay, loss, windows, rng=link_rng(seed, uav_id, direction), order=order)
