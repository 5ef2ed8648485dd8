"""Vehicle-side logic shared by the ROS vehicle node and the in-process simulator.

A :class:`VehicleCore` couples an :class:`~netuav_vehicle.input_buffer.InputBuffer`
(uplink delay compensation, paper Sec. II-B) with the vehicle's trajectory
reference ``x*(k)``, which its position controller tracks (Sec. II-A). At
every control tick the buffer picks ``u(k)`` from the newest received
sequence; how the vehicle turns it into a reference is its ``tracking``:

``smoothed`` (default)
    ``v u(k) / T`` is a velocity command; the vehicle's
    :class:`~netuav_vehicle.reference_smoother.TrajectorySmoother` shapes it
    into a jerk- and acceleration-limited trajectory (the profile's limits,
    PX4 defaults), and the position controller tracks its position, velocity
    and acceleration. The planner's model (eqs. 2-3, ``x(k+1) = x(k) + v
    u(k)``) does not know the shaping: that is what is left to learn.
``mismatched``
    The setpoint integrates the planning model exactly, ``s(k+1) = s(k) + v
    u(k)``, and is handed to the position controller as a fixed position
    (no feed-forward): the vehicle lags every ramp of its reference, so its
    *position* is not the state the planner's model describes.

In failsafe the buffer yields ``u = (0, 0)``: the reference comes to rest
(hold position). An optional :class:`~netuav_vehicle.wind.WindModel` sets the
quadrotor's wind at every tick. With ``|u| <= 1``, ``v = 0.05`` and a 0.1 s
period the commanded speed is at most 0.5 m/s per axis.

Physics is *not* stepped here: the caller advances the
:class:`~netuav_vehicle.quadrotor.QuadrotorWorld` (``physics_hz *
control_period`` steps per tick, i.e. 24 at 240 Hz and 10 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from netuav_common.validation import finite_float, int_at_least, positive_float
from netuav_vehicle.input_buffer import BufferOutput, InputBuffer
from netuav_vehicle.quadrotor import Quadrotor
from netuav_vehicle.reference_smoother import TrajectorySmoother
from netuav_vehicle.sequence_check import Offer
from netuav_vehicle.wind import WindModel

__all__ = ["TRACKING_MODES", "TickReport", "Measurement", "VehicleCore"]

#: How a vehicle turns its planned inputs into the reference it tracks (see the module docstring).
TRACKING_MODES = ("smoothed", "mismatched")


@dataclass
class TickReport:
    """What one control tick did.

    Attributes
    ----------
    stamp : float
        Tick time [s].
    input : tuple of float
        Applied input ``u(k)``; ``(0, 0)`` in failsafe.
    index : int
        1-based buffer element used; 0 in failsafe.
    failsafe : bool
        True if the buffer had no usable element (setpoint held).
    setpoint : numpy.ndarray
        Trajectory reference after the update (at the next tick), ``(x, y, z)`` [m], shape (3,).
    uplink_delay_s : float
        Age of the held sequence [s] (NaN if none received).
    seq : int
        Sequence number of the held sequence (-1 if none).
    reason : str
        Buffer selection reason (see :class:`BufferOutput`).
    """

    stamp: float
    input: tuple[float, float]
    index: int
    failsafe: bool
    setpoint: np.ndarray
    uplink_delay_s: float
    seq: int
    reason: str


@dataclass
class Measurement:
    """State the vehicle publishes at ``f_l`` (the observation ``y`` of the paper).

    Attributes
    ----------
    stamp : float
        Measurement time (vehicle clock) [s].
    uav_id : int
        Vehicle id.
    seq : int
        Measurement counter (0, 1, 2, ...), per vehicle.
    position : numpy.ndarray
        World ENU position [m], shape (3,).
    attitude : numpy.ndarray
        Roll, pitch, yaw [rad], shape (3,).
    velocity : numpy.ndarray
        World-frame velocity [m/s], shape (3,).
    applied_input : tuple of float
        Input applied at the latest control tick (``(0, 0)`` before any).
    buffer_index : int
        1-based buffer element used at the latest tick (0 = failsafe/none).
    failsafe : bool
        Failsafe flag of the latest tick (True before the first tick).
    setpoint : numpy.ndarray
        The trajectory reference ``x*`` the position controller tracks now,
        (x, y, z) [m], shape (3,): the planner state of ``planner_state:
        reference``.
    """

    stamp: float
    uav_id: int
    seq: int
    position: np.ndarray
    attitude: np.ndarray
    velocity: np.ndarray
    applied_input: tuple[float, float]
    buffer_index: int
    failsafe: bool
    setpoint: np.ndarray


def _hermite(p0: float, v0: float, p1: float, v1: float, period: float) -> tuple[float, float]:
    """Acceleration and jerk at the start of the cubic from (p0, v0) to (p1, v1) over ``period``."""
    jerk = 12.0 * ((v1 - v0) * period / 2.0 - (p1 - p0 - v0 * period)) / period ** 3
    return (v1 - v0) / period - jerk * period / 2.0, jerk


class VehicleCore:
    """Uplink buffer + setpoint integrator of one UAV.

    Parameters
    ----------
    uav_id : int
        Vehicle id, >= 0.
    quad : Quadrotor
        The simulated vehicle whose position setpoint is driven.  The planar
        setpoint starts at its current (x, y) position.
    control_period : float, optional
        Control period ``1 / f_l`` [s], > 0; default 0.1.
    v : float, optional
        Planning-model gain ``B = v I`` [m per tick per unit input], > 0;
        default 0.05 (paper Sec. VI).
    altitude : float, optional
        Fixed altitude setpoint [m], finite and > 0; default 1.0.
    expected_length : int or None, optional
        Required sequence length ``Nu`` (see :class:`InputBuffer`).
    tracking : str, optional
        One of :data:`TRACKING_MODES` (default ``smoothed``; see the module
        docstring). The smoother takes the quadrotor's profile's limits.
    wind : WindModel or None, optional
        Wind disturbance; at every :meth:`control_tick` the quadrotor's wind
        is set to ``wind.velocity(now_s)``.  None (default): still air.
    """

    def __init__(
        self,
        uav_id: int,
        quad: Quadrotor,
        control_period: float = 0.1,
        v: float = 0.05,
        altitude: float = 1.0,
        expected_length: int | None = None,
        tracking: str = "smoothed",
        wind: WindModel | None = None,
    ) -> None:
        if not isinstance(quad, Quadrotor):
            raise ValueError(f"quad must be a Quadrotor, got {type(quad).__name__}")
        self._v = positive_float(v, "v")
        self._altitude = positive_float(altitude, "altitude")
        self._uav_id = int_at_least(uav_id, "uav_id", 0)
        self._quad = quad
        # InputBuffer validates control_period and expected_length.
        self._buffer = InputBuffer(control_period=control_period, expected_length=expected_length)
        self._period = self._buffer.control_period
        if tracking not in TRACKING_MODES:
            raise ValueError(f"tracking must be one of {', '.join(TRACKING_MODES)}, got {tracking!r}")
        self._tracking = tracking
        if wind is not None and not isinstance(wind, WindModel):
            raise ValueError(f"wind must be a WindModel or None, got {type(wind).__name__}")
        self._wind = wind

        pos = quad.state().position
        self._sx = float(pos[0])
        self._sy = float(pos[1])
        self._smoother = TrajectorySmoother(quad.params.smoother, self._sx, self._sy) \
            if tracking == "smoothed" else None
        self._last_input: tuple[float, float] = (0.0, 0.0)
        self._last_index = 0
        self._last_failsafe = True
        self._meas_seq = 0
        self._ticks = 0
        quad.set_position_setpoint(self._sx, self._sy, self._altitude)

    def retune(self, v: float) -> None:
        """Change the planning gain ``v`` from the next tick on (``tracking`` is fixed: the smoother has state)."""
        self._v = positive_float(v, "v")

    # ------------------------------------------------------------ properties
    @property
    def uav_id(self) -> int:
        """Vehicle id."""
        return self._uav_id

    @property
    def quad(self) -> Quadrotor:
        """The driven quadrotor."""
        return self._quad

    @property
    def buffer(self) -> InputBuffer:
        """The uplink input buffer (counters, held sequence)."""
        return self._buffer

    @property
    def control_period(self) -> float:
        """Control period [s]."""
        return self._period

    @property
    def v(self) -> float:
        """Planning-model gain ``v``."""
        return self._v

    @property
    def altitude(self) -> float:
        """Altitude setpoint [m]."""
        return self._altitude

    @property
    def setpoint(self) -> np.ndarray:
        """The trajectory reference ``x*`` now ``(x, y, z)`` [m], shape (3,)."""
        return np.array((self._sx, self._sy, self._altitude))

    @property
    def tick_count(self) -> int:
        """Number of control ticks run."""
        return self._ticks

    # ---------------------------------------------------------------- API
    def receive_sequence(self, stamp_s: float, inputs: np.ndarray, seq: int = 0) -> bool:
        """Hand a received input sequence to the buffer.

        Parameters
        ----------
        stamp_s : float
            Ground-side stamp of the sequence [s].
        inputs : array_like, shape (Nu, 2)
            Input sequence ``u(k+j-1|k)``.
        seq : int, optional
            Sender's sequence number.

        Returns
        -------
        bool
            True if the sequence is now the held one (see
            :meth:`InputBuffer.offer`).

        Raises
        ------
        ValueError
            For non-finite or wrongly shaped data.
        """
        return self._buffer.offer(stamp_s, inputs, seq)

    def offer_sequence(self, stamp_s: float, inputs: np.ndarray, seq: int = 0) -> Offer:
        """Like :meth:`receive_sequence`, but say what happened.

        Returns
        -------
        Offer
            ``ACCEPTED`` (now the held sequence), ``DUPLICATE`` (same stamp
            as the held one) or ``REORDERED`` (older than the held one); the
            last two leave the buffer unchanged.

        Raises
        ------
        ValueError
            For non-finite or wrongly shaped data (buffer unchanged).
        """
        held = self._buffer.latest_stamp
        if self._buffer.offer(stamp_s, inputs, seq):
            return Offer.ACCEPTED
        return Offer.DUPLICATE if held is not None and float(stamp_s) == held else Offer.REORDERED

    def on_clock_jump(self, delta_s: float) -> str:
        """The clock jumped by ``delta_s``: drop a plan from the old timeline (backwards), move the wind's time."""
        dropped = self._buffer.on_clock_jump(delta_s)
        if self._wind is not None:
            self._wind.shift_time(delta_s)
        if delta_s < 0.0:
            return "held plan dropped, waiting for the next one" if dropped else "no plan held"
        return "treated as a gap"

    def control_tick(self, now_s: float) -> TickReport:
        """Run one control tick at time ``now_s``.

        Selects ``u(k)`` from the buffer, advances the reference over the
        period (see ``tracking``; ``u = 0`` in failsafe), hands it to the
        quadrotor's position controller and, with a wind model, sets its wind.

        Parameters
        ----------
        now_s : float
            Current vehicle time [s]; finite.

        Returns
        -------
        TickReport
            Applied input, buffer index, failsafe flag and new setpoint.

        Raises
        ------
        ValueError
            If ``now_s`` is not finite.
        """
        out: BufferOutput = self._buffer.select(now_s)
        u1, u2 = out.input
        if not (math.isfinite(u1) and math.isfinite(u2)):  # defence in depth: never move on NaN
            u1 = u2 = 0.0
        v = self._v
        if self._smoother is None:
            # Planning model x(k+1) = x(k) + v u(k), handed over as a fixed position.
            self._sx += v * u1
            self._sy += v * u2
            self._quad.set_position_setpoint(self._sx, self._sy, self._altitude)
        else:
            # The planned velocity, shaped over this period. The controller follows the shaped
            # trajectory from where it is now along the cubic that meets its position and velocity at
            # the period's end, so the setpoint is continuous at every tick (the smoother's own profile
            # differs from that cubic by at most j T^3 / 96 within the period).
            period = self._period
            start = [(axis.state.position, axis.state.velocity) for axis in self._smoother.axes]
            end = self._smoother.step(v * u1 / period, v * u2 / period, period)
            (x0, vx0), (y0, vy0) = start
            (ax, jx), (ay, jy) = (_hermite(p0, v0, e.position, e.velocity, period)
                                  for (p0, v0), e in zip(start, end, strict=True))
            self._quad.set_trajectory_setpoint((x0, y0, self._altitude), (vx0, vy0), (ax, ay), (jx, jy))
            self._sx, self._sy = end[0].position, end[1].position
        if self._wind is not None:
            self._quad.set_wind(*self._wind.velocity(now_s))
        self._last_input = (u1, u2)
        self._last_index = out.index
        self._last_failsafe = out.failsafe
        self._ticks += 1
        return TickReport(
            stamp=float(now_s),
            input=(u1, u2),
            index=out.index,
            failsafe=out.failsafe,
            setpoint=self.setpoint,
            uplink_delay_s=out.uplink_delay_s,
            seq=out.seq,
            reason=out.reason,
        )

    def measure(self, now_s: float) -> Measurement:
        """Measure the vehicle state at time ``now_s`` (what it publishes).

        Parameters
        ----------
        now_s : float
            Measurement time [s]; finite.

        Returns
        -------
        Measurement
            Stamp, id, counter, position, attitude, velocity and the latest
            tick's input, buffer index and failsafe flag.

        Raises
        ------
        ValueError
            If ``now_s`` is not finite.
        """
        stamp = finite_float(now_s, "now_s")
        st = self._quad.state()
        m = Measurement(
            stamp=stamp,
            uav_id=self._uav_id,
            seq=self._meas_seq,
            position=st.position,
            attitude=st.attitude,
            velocity=st.velocity,
            applied_input=self._last_input,
            buffer_index=self._last_index,
            failsafe=self._last_failsafe,
            setpoint=self.setpoint,
        )
        self._meas_seq += 1
        return m
