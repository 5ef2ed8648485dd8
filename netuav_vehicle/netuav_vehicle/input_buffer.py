"""Uplink input buffer of a UAV (paper Sec. II-B).

The ground-side MPC sends, at step k, the whole control sequence
``u(k+j-1|k), j = 1..Nu`` stamped with the time it was computed.  The UAV
keeps only the sequence with the latest time stamp and, at each control tick,
applies element ``round(f_l * tau_u) + 1`` (1-based) of it, where ``tau_u`` is
the age of that sequence (the uplink delay plus the time since it arrived) and
``f_l = 1 / control_period``.  This way the element applied is the one the MPC
planned for the current instant.

If no sequence has arrived yet, if the sequence is exhausted (the needed
element lies beyond its end), or if its stamp lies in the future by more than
the clock tolerance, the buffer reports *failsafe*: the input is ``(0, 0)``,
which under the planning model ``x(k+1) = x(k) + v u(k)`` means "hold
position" (the position setpoint stops moving).

Rounding rule
-------------
``round`` is the nearest integer with halves rounded up, computed as
``floor(x + 0.5 + ROUNDING_TOLERANCE)`` with ``x = delay / period``.  The small
tolerance (in units of control periods) makes exact half-step delays round up
despite binary floating point: ``0.15 / 0.1`` evaluates to
``1.4999999999999998`` and would otherwise round to 1 instead of 2.  The
tolerance is 1e-6 periods (0.1 microseconds at 10 Hz), far below any network
jitter, yet larger than the representation error of float-second stamps up to
~1e5 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from netuav_common.timing import ROUNDING_TOLERANCE, delay_steps
from netuav_common.validation import finite_float, int_at_least, nonneg_float, positive_float

__all__ = [
    "ROUNDING_TOLERANCE",
    "delay_steps",
    "BufferOutput",
    "InputBuffer",
]


@dataclass
class BufferOutput:
    """Result of :meth:`InputBuffer.select`.

    Attributes
    ----------
    input : tuple of float
        Input ``(u1, u2)`` to apply; ``(0.0, 0.0)`` in failsafe (hold position).
    index : int
        1-based element of the sequence that was used; 0 in failsafe.
    failsafe : bool
        True when no valid element was available.
    uplink_delay_s : float
        Age ``tau_u = now - stamp`` of the held sequence [s]; NaN when no
        sequence has been received (there is no delay to report).
    sequence_stamp : float
        Stamp of the held sequence [s]; NaN when none has been received.
    seq : int
        Sequence number given with the held sequence; -1 when none.
    reason : str
        ``"ok"``, ``"no_sequence"``, ``"exhausted"`` (delay ran past the end
        of the sequence) or ``"future_stamp"`` (stamp later than now by more
        than the clock tolerance).
    """

    input: tuple[float, float]
    index: int
    failsafe: bool
    uplink_delay_s: float
    sequence_stamp: float
    seq: int = -1
    reason: str = "ok"


class InputBuffer:
    """Keeps the newest received input sequence and picks the element to apply.

    Parameters
    ----------
    control_period : float, optional
        Control period ``1 / f_l`` [s], finite and > 0; default 0.1 (10 Hz,
        the paper's sampling interval).
    expected_length : int or None, optional
        If given (>= 1), every offered sequence must have exactly this many
        elements (the MPC's ``Nu``); otherwise any length >= 1 is accepted.
    clock_tolerance_s : float, optional
        How far in the future [s] a sequence stamp may be (clock skew between
        ground and vehicle) and still be used as zero delay; finite, >= 0,
        default 1e-3.
    """

    def __init__(
        self,
        control_period: float = 0.1,
        expected_length: int | None = None,
        clock_tolerance_s: float = 1e-3,
    ) -> None:
        self._period = positive_float(control_period, "control_period")
        self._expected_length = None if expected_length is None else int_at_least(expected_length, "expected_length", 1)
        self._clock_tol = nonneg_float(clock_tolerance_s, "clock_tolerance_s")

        # Stored as plain tuples: select() runs every tick and indexing a
        # tuple is much cheaper than building arrays.
        self._sequence: tuple[tuple[float, float], ...] = ()
        self._stamp: float | None = None
        self._seq = -1

        self._accepted = 0
        self._rejected_stale = 0
        self._rejected_invalid = 0
        self._failsafe_count = 0

    # ------------------------------------------------------------ properties
    @property
    def control_period(self) -> float:
        """Control period [s]."""
        return self._period

    @property
    def expected_length(self) -> int | None:
        """Required sequence length, or None if any length is accepted."""
        return self._expected_length

    @property
    def has_sequence(self) -> bool:
        """True once a sequence has been accepted."""
        return self._stamp is not None

    @property
    def latest_stamp(self) -> float | None:
        """Stamp of the held sequence [s], or None."""
        return self._stamp

    @property
    def latest_seq(self) -> int:
        """Sequence number of the held sequence, or -1."""
        return self._seq

    @property
    def sequence_length(self) -> int:
        """Number of elements of the held sequence (0 if none)."""
        return len(self._sequence)

    @property
    def sequence(self) -> np.ndarray:
        """Copy of the held sequence, shape (Nu, 2) (Nu = 0 if none)."""
        return np.array(self._sequence, dtype=float).reshape(-1, 2)

    @property
    def accepted_count(self) -> int:
        """Offers that replaced the held sequence."""
        return self._accepted

    @property
    def rejected_stale_count(self) -> int:
        """Offers discarded because their stamp was not newer."""
        return self._rejected_stale

    @property
    def rejected_invalid_count(self) -> int:
        """Offers refused with ValueError (shape, length or non-finite)."""
        return self._rejected_invalid

    @property
    def rejected_count(self) -> int:
        """All refused offers (stale + invalid)."""
        return self._rejected_stale + self._rejected_invalid

    @property
    def failsafe_count(self) -> int:
        """Calls of :meth:`select` that returned failsafe."""
        return self._failsafe_count

    # ---------------------------------------------------------------- API
    def offer(self, stamp_s: float, inputs: np.ndarray, seq: int = 0) -> bool:
        """Offer a received sequence; keep it if its stamp is the newest.

        Parameters
        ----------
        stamp_s : float
            Time the sequence was computed (ground clock) [s]; finite.
        inputs : array_like, shape (Nu, 2)
            ``u(k+j-1|k)`` for ``j = 1..Nu``; all finite, ``Nu >= 1`` (and
            equal to ``expected_length`` if set).
        seq : int, optional
            Sender's sequence number, kept for diagnostics.

        Returns
        -------
        bool
            True if the sequence now is the held one; False if it was
            discarded because its stamp is older than or equal to the held
            one (reordered or duplicated packet).

        Raises
        ------
        ValueError
            If the stamp or any input is not finite, or ``inputs`` has the
            wrong shape or length.  The held sequence is left unchanged.
        """
        try:
            stamp = finite_float(stamp_s, "stamp_s")
            try:
                arr = np.asarray(inputs, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"inputs must be a numeric array of shape (Nu, 2), got {inputs!r}") from None
            if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
                raise ValueError(f"inputs must have shape (Nu, 2) with Nu >= 1, got {arr.shape}")
            if self._expected_length is not None and arr.shape[0] != self._expected_length:
                raise ValueError(
                    f"inputs must have exactly expected_length={self._expected_length} rows, got {arr.shape[0]}"
                )
            if not np.isfinite(arr).all():
                raise ValueError("inputs must be finite (NaN/inf found)")
        except ValueError:
            self._rejected_invalid += 1
            raise

        # Newest stamp wins; an equal stamp is a duplicate of what we hold.
        if self._stamp is not None and stamp <= self._stamp:
            self._rejected_stale += 1
            return False
        self._sequence = tuple((float(r[0]), float(r[1])) for r in arr.tolist())
        self._stamp = stamp
        self._seq = int(seq)
        self._accepted += 1
        return True

    def select(self, now_s: float) -> BufferOutput:
        """Choose the input to apply at time ``now_s``.

        Element ``delay_steps(now_s - stamp, control_period) + 1`` (1-based)
        of the held sequence is used.  Failsafe (input ``(0, 0)``, "hold
        position", ``index = 0``) when there is no sequence, the index runs
        past the end, or the stamp is later than ``now_s`` by more than
        ``clock_tolerance_s`` (smaller negative ages count as zero delay).

        Parameters
        ----------
        now_s : float
            Current time on the vehicle clock [s]; finite.

        Returns
        -------
        BufferOutput
            The chosen input and diagnostics.

        Raises
        ------
        ValueError
            If ``now_s`` is not finite.
        """
        now = finite_float(now_s, "now_s")
        stamp = self._stamp
        if stamp is None:
            self._failsafe_count += 1
            return BufferOutput((0.0, 0.0), 0, True, math.nan, math.nan, -1, "no_sequence")
        tau = now - stamp
        if tau < -self._clock_tol:
            self._failsafe_count += 1
            return BufferOutput((0.0, 0.0), 0, True, tau, stamp, self._seq, "future_stamp")
        index = delay_steps(tau if tau > 0.0 else 0.0, self._period) + 1
        if index > len(self._sequence):
            self._failsafe_count += 1
            return BufferOutput((0.0, 0.0), 0, True, tau, stamp, self._seq, "exhausted")
        return BufferOutput(self._sequence[index - 1], index, False, tau, stamp, self._seq, "ok")

    def on_clock_jump(self, delta_s: float) -> bool:
        """The clock jumped by ``delta_s``; True if the held sequence was dropped.

        Backwards: the held sequence is stamped on the old timeline (in the
        future now, so it would never run out and every new sequence would
        look older), so it is dropped; the next one that arrives is taken.
        Forwards: nothing to do, the held sequence runs out as after a gap.
        """
        if delta_s < 0.0 and self._stamp is not None:
            self.reset()
            return True
        return False

    def reset(self) -> None:
        """Forget the held sequence (counters are kept)."""
        self._sequence = ()
        self._stamp = None
        self._seq = -1
