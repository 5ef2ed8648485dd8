"""Packet-loss models for emulated UAV links.

Randomness comes only from the ``numpy.random.Generator`` passed to
:meth:`LossModel.drop`.  Models may be stateful (Gilbert-Elliott), so use one
instance per link direction.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np

from netuav_common.validation import check_keys, finite_float, require_mapping

__all__ = [
    "BernoulliLoss",
    "GilbertElliottLoss",
    "LossModel",
    "NoLoss",
    "loss_model_from_spec",
]


def _as_prob(value: Any, name: str) -> float:
    p = finite_float(value, name)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {p!r}")
    return p


class LossModel(ABC):
    """Interface of a packet-loss model."""

    @abstractmethod
    def drop(self, rng: np.random.Generator) -> bool:
        """Decide whether the next packet is lost.

        Parameters
        ----------
        rng : numpy.random.Generator
            The only source of randomness used.

        Returns
        -------
        bool
            ``True`` if the packet is dropped.
        """

    @abstractmethod
    def loss_rate(self) -> float:
        """Configured long-run (stationary) fraction of packets lost."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """JSON-able description: ``{"type": ..., <parameters>}`` for reports."""

    def reset(self) -> None:  # noqa: B027 - intentionally a no-op default
        """Return to the initial state (no-op for memoryless models)."""


class NoLoss(LossModel):
    """Never drops a packet (and draws no random numbers)."""

    def drop(self, rng: np.random.Generator) -> bool:
        return False

    def loss_rate(self) -> float:
        return 0.0

    def describe(self) -> dict[str, Any]:
        return {"type": "none"}

    def __repr__(self) -> str:
        return "NoLoss()"


class BernoulliLoss(LossModel):
    """Independent loss: each packet is dropped with probability ``p``.

    Parameters
    ----------
    p : float
        Drop probability in ``[0, 1]``.
    """

    def __init__(self, p: float) -> None:
        self.p = _as_prob(p, "p")

    def drop(self, rng: np.random.Generator) -> bool:
        return bool(rng.random() < self.p)

    def loss_rate(self) -> float:
        return self.p

    def describe(self) -> dict[str, Any]:
        return {"type": "bernoulli", "p": self.p}

    def __repr__(self) -> str:
        return f"BernoulliLoss({self.p!r})"


_GE_INITIAL = ("good", "bad", "stationary")


class GilbertElliottLoss(LossModel):
    """Bursty loss: a two-state (good/bad) Markov chain, one step per packet.

    For each packet the loss is drawn with the loss probability of the
    current state, then the chain moves (good -> bad with ``p_good_to_bad``,
    bad -> good with ``p_bad_to_good``).

    Closed forms (used as test oracles):

    * stationary ``pi_bad = p_gb / (p_gb + p_bg)``, ``pi_good = 1 - pi_bad``;
    * long-run loss rate ``pi_bad * loss_in_bad + pi_good * loss_in_good``;
    * with the default ``loss_in_good=0, loss_in_bad=1`` (the Gilbert model),
      loss bursts are sojourns in the bad state, geometric with mean
      ``1 / p_bad_to_good`` packets.

    Parameters
    ----------
    p_good_to_bad : float
        Per-packet transition probability good -> bad, in ``[0, 1]``.
    p_bad_to_good : float
        Per-packet transition probability bad -> good, in ``[0, 1]``.
        ``p_good_to_bad + p_bad_to_good`` must be > 0.
    loss_in_good : float, default 0.0
        Drop probability in the good state, in ``[0, 1]``.
    loss_in_bad : float, default 1.0
        Drop probability in the bad state, in ``[0, 1]``.
    initial_state : {"good", "bad", "stationary"}, default "good"
        State of the first packet; ``"stationary"`` draws it from the
        stationary distribution (using the rng at the first :meth:`drop`).
    """

    def __init__(
        self,
        p_good_to_bad: float,
        p_bad_to_good: float,
        loss_in_good: float = 0.0,
        loss_in_bad: float = 1.0,
        initial_state: str = "good",
    ) -> None:
        self.p_good_to_bad = _as_prob(p_good_to_bad, "p_good_to_bad")
        self.p_bad_to_good = _as_prob(p_bad_to_good, "p_bad_to_good")
        if self.p_good_to_bad + self.p_bad_to_good <= 0.0:
            raise ValueError(
                "p_good_to_bad + p_bad_to_good must be > 0, got 0 for both "
                "(the chain would never leave its initial state)"
            )
        self.loss_in_good = _as_prob(loss_in_good, "loss_in_good")
        self.loss_in_bad = _as_prob(loss_in_bad, "loss_in_bad")
        if initial_state not in _GE_INITIAL:
            raise ValueError(f"initial_state must be one of {list(_GE_INITIAL)}, got {initial_state!r}")
        self.initial_state = initial_state
        self._bad: bool | None = None
        self.reset()

    @property
    def pi_bad(self) -> float:
        """Stationary probability of the bad state."""
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)

    @property
    def mean_bad_sojourn(self) -> float:
        """Mean number of consecutive packets spent in the bad state, ``1/p_bg``."""
        return float("inf") if self.p_bad_to_good == 0.0 else 1.0 / self.p_bad_to_good

    @property
    def in_bad_state(self) -> bool | None:
        """Current state (``None`` before the first packet in stationary mode)."""
        return self._bad

    def reset(self) -> None:
        self._bad = {"good": False, "bad": True, "stationary": None}[self.initial_state]

    def drop(self, rng: np.random.Generator) -> bool:
        if self._bad is None:
            self._bad = bool(rng.random() < self.pi_bad)
        lost = bool(rng.random() < (self.loss_in_bad if self._bad else self.loss_in_good))
        flip = self.p_bad_to_good if self._bad else self.p_good_to_bad
        if rng.random() < flip:
            self._bad = not self._bad
        return lost

    def loss_rate(self) -> float:
        pb = self.pi_bad
        return pb * self.loss_in_bad + (1.0 - pb) * self.loss_in_good

    def describe(self) -> dict[str, Any]:
        return {
            "type": "gilbert_elliott",
            "p_good_to_bad": self.p_good_to_bad,
            "p_bad_to_good": self.p_bad_to_good,
            "loss_in_good": self.loss_in_good,
            "loss_in_bad": self.loss_in_bad,
            "initial_state": self.initial_state,
            "stationary_loss_rate": self.loss_rate(),
        }

    def __repr__(self) -> str:
        return (
            f"GilbertElliottLoss(p_good_to_bad={self.p_good_to_bad!r}, "
            f"p_bad_to_good={self.p_bad_to_good!r}, loss_in_good={self.loss_in_good!r}, "
            f"loss_in_bad={self.loss_in_bad!r}, initial_state={self.initial_state!r})"
        )


LOSS_TYPES = ("none", "bernoulli", "gilbert_elliott")


def loss_model_from_spec(spec: Mapping[str, Any] | None, where: str = "loss") -> LossModel:
    """Build a loss model from a plain (JSON/YAML) dict.

    Accepted forms::

        {"type": "none"}                       # also: spec None
        {"type": "bernoulli", "p": 0.05}
        {"type": "gilbert_elliott", "p_good_to_bad": 0.01, "p_bad_to_good": 0.3,
         "loss_in_good": 0.0, "loss_in_bad": 1.0, "initial_state": "good"}

    Parameters
    ----------
    spec : mapping or None
        The specification; ``None`` means no loss.
    where : str, default "loss"
        Location of ``spec`` in the configuration, used in error messages.

    Raises
    ------
    ValueError
        On an unknown type or key, a missing key or an invalid value; the
        message names ``where`` and the parameter.
    """
    if spec is None:
        return NoLoss()
    spec = require_mapping(spec, where)
    kind = spec.get("type")
    if kind not in LOSS_TYPES:
        raise ValueError(f"{where}.type must be one of {list(LOSS_TYPES)}, got {kind!r}")
    if kind == "none":
        check_keys(spec, where, ["type"])
        return NoLoss()
    if kind == "bernoulli":
        check_keys(spec, where, ["type", "p"])
        return BernoulliLoss(_as_prob(spec["p"], f"{where}.p"))
    check_keys(
        spec,
        where,
        ["type", "p_good_to_bad", "p_bad_to_good"],
        ["loss_in_good", "loss_in_bad", "initial_state"],
    )
    init = spec.get("initial_state", "good")
    if init not in _GE_INITIAL:
        raise ValueError(f"{where}.initial_state must be one of {list(_GE_INITIAL)}, got {init!r}")
    try:
        return GilbertElliottLoss(
            _as_prob(spec["p_good_to_bad"], f"{where}.p_good_to_bad"),
            _as_prob(spec["p_bad_to_good"], f"{where}.p_bad_to_good"),
            _as_prob(spec.get("loss_in_good", 0.0), f"{where}.loss_in_good"),
            _as_prob(spec.get("loss_in_bad", 1.0), f"{where}.loss_in_bad"),
            initial_state=init,
        )
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None
