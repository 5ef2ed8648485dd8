"""Crazyflie-class quadrotors simulated with pybullet (DIRECT mode).

Frames follow REP-103: the world is ENU (x east, y north, z up), the body is
FLU (x forward, y left, z up); metres, seconds, radians.  Attitude is reported
as roll/pitch/yaw of the ZYX (yaw-pitch-roll) convention, ``R = Rz Ry Rx``.

This module is the pybullet side only: it creates the bodies, reads their
state and applies the world wrench.  The cascaded controller is
:mod:`~netuav_vehicle.controllers`; the mixer, first-order motor lag, rotor
forces and linear drag on the air-relative velocity (``F = -c (v - w)`` with
the horizontal wind ``w`` of :meth:`Quadrotor.set_wind`) are
:mod:`~netuav_vehicle.airframe`.

Performance note: each physics step reads the body state with exactly two
pybullet calls and writes it with two (one force, one torque), because the
in-process simulator steps two vehicles 14,400 times per simulated minute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import TracebackType

import numpy as np
import pybullet as p

from netuav_vehicle.airframe import Airframe, Motors
from netuav_vehicle.controllers import CascadedController
from netuav_vehicle.frames import euler_from_quaternion, rotation_from_quaternion
from netuav_vehicle.profiles import GRAVITY, QuadrotorParams

__all__ = [
    "QuadrotorParams",
    "QuadrotorState",
    "Quadrotor",
    "QuadrotorWorld",
]


def _finite_vec3(name: str, values: object) -> tuple[float, float, float]:
    """Validate a 3-vector of finite reals and return it as floats."""
    try:
        x, y, z = (float(v) for v in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of 3 finite floats, got {values!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} must be finite, got {(x, y, z)!r}")
    return x, y, z


@dataclass
class QuadrotorState:
    """Measured state of one quadrotor.

    Attributes
    ----------
    position : numpy.ndarray
        World (ENU) position of the centre of mass [m], shape (3,).
    attitude : numpy.ndarray
        Roll, pitch, yaw [rad] (ZYX convention), shape (3,).
    velocity : numpy.ndarray
        World-frame linear velocity [m/s], shape (3,).
    angular_velocity : numpy.ndarray
        World-frame angular velocity [rad/s], shape (3,).
    """

    position: np.ndarray
    attitude: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray


class Quadrotor:
    """One simulated quadrotor with its cascaded PID controller.

    Instances are created by :meth:`QuadrotorWorld.add_vehicle`; do not build
    them directly.  Physics advances only through :meth:`QuadrotorWorld.step`.
    """

    def __init__(
        self,
        world: QuadrotorWorld,
        body_id: int,
        params: QuadrotorParams,
        initial_position: tuple[float, float, float],
        dt: float,
        position_divider: int,
    ) -> None:
        self._world = world
        self._body = body_id
        self._cid = world.client_id
        self._params = params
        self._controller = CascadedController(params, initial_position, dt, position_divider)
        self._motors = Motors(params, dt)
        self._airframe = Airframe(params)

        # Cached pybullet bindings: attribute lookups on the module cost time.
        self._get_pose = p.getBasePositionAndOrientation
        self._get_vel = p.getBaseVelocity
        self._apply_force = p.applyExternalForce
        self._apply_torque = p.applyExternalTorque
        self._world_frame = p.WORLD_FRAME

    # ------------------------------------------------------------------ API
    @property
    def params(self) -> QuadrotorParams:
        """Parameters this vehicle was created with."""
        return self._params

    @property
    def body_id(self) -> int:
        """pybullet body unique id."""
        return self._body

    @property
    def motor_rpm(self) -> tuple[float, float, float, float]:
        """Current (lagged) rotor speeds [rpm], motors 0..3.

        Motor 0 is front-right, 1 rear-right, 2 rear-left, 3 front-left.
        """
        return self._motors.speeds

    @property
    def position_setpoint(self) -> tuple[float, float, float]:
        """Current position setpoint [m] (world ENU)."""
        sp = self._controller.setpoint
        return (sp.x, sp.y, sp.z)

    def set_position_setpoint(
        self,
        x: float,
        y: float,
        z: float,
        vx: float = 0.0,
        vy: float = 0.0,
        vz: float = 0.0,
    ) -> None:
        """Set the position setpoint and optional velocity feed-forward.

        Parameters
        ----------
        x, y, z : float
            World (ENU) position setpoint [m]; must be finite.
        vx, vy, vz : float, optional
            Setpoint velocity [m/s] used as derivative-term reference
            (feed-forward for moving setpoints); must be finite.  Default 0,
            i.e. a fixed setpoint.

        Raises
        ------
        ValueError
            If any argument is not a finite real number.
        """
        sx, sy, sz = _finite_vec3("position setpoint (x, y, z)", (x, y, z))
        svx, svy, svz = _finite_vec3("velocity feed-forward (vx, vy, vz)", (vx, vy, vz))
        self._controller.hold(sx, sy, sz, svx, svy, svz)

    def set_trajectory_setpoint(
        self,
        position: tuple[float, float, float],
        velocity_xy: tuple[float, float],
        acceleration_xy: tuple[float, float],
        jerk_xy: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Set a moving horizontal setpoint: position, velocity, acceleration and jerk now.

        Until the next call the position controller tracks
        ``p + v tau + a tau^2 / 2 + j tau^3 / 6`` with its velocity and
        acceleration as feed-forward (``tau`` the time since this call), the
        kinematic trajectory a smoother hands its position controller (PX4's
        trajectory setpoint: position, velocity and acceleration). Altitude
        holds.

        Raises
        ------
        ValueError
            If any value is not finite.
        """
        vx, vy, _ = _finite_vec3("trajectory velocity (vx, vy)", (*velocity_xy, 0.0))
        ax, ay, _ = _finite_vec3("trajectory acceleration (ax, ay)", (*acceleration_xy, 0.0))
        jx, jy, _ = _finite_vec3("trajectory jerk (jx, jy)", (*jerk_xy, 0.0))
        pos = _finite_vec3("position setpoint (x, y, z)", position)
        self._controller.track(pos, vx, vy, ax, ay, jx, jy)

    def set_wind(self, wx: float, wy: float) -> None:
        """Set the horizontal wind velocity (east, north) [m/s] the drag acts against.

        The controller does not know the wind; it is a disturbance.

        Raises
        ------
        ValueError
            If either component is not finite.
        """
        x, y = float(wx), float(wy)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"wind (wx, wy) must be finite, got {(wx, wy)!r}")
        self._airframe.wind = (x, y)

    @property
    def wind(self) -> tuple[float, float]:
        """Current horizontal wind velocity (east, north) [m/s]."""
        return self._airframe.wind

    def set_yaw_setpoint(self, yaw: float) -> None:
        """Set the yaw setpoint [rad] (finite; wrapped to (-pi, pi]).

        Raises
        ------
        ValueError
            If ``yaw`` is not finite.
        """
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be finite, got {yaw!r}")
        self._controller.set_yaw(yaw)

    def state(self) -> QuadrotorState:
        """Read the current state from pybullet.

        Returns
        -------
        QuadrotorState
            Position, attitude (roll, pitch, yaw), world velocity and
            world angular velocity, all as float arrays of shape (3,).
        """
        pos, orn = p.getBasePositionAndOrientation(self._body, physicsClientId=self._cid)
        lin, ang = p.getBaseVelocity(self._body, physicsClientId=self._cid)
        return QuadrotorState(
            position=np.array(pos, dtype=float),
            attitude=np.array(euler_from_quaternion(*orn), dtype=float),
            velocity=np.array(lin, dtype=float),
            angular_velocity=np.array(ang, dtype=float),
        )

    # ------------------------------------------------------------ internals
    def _control_step(self) -> None:
        """Read the body state, run controller and airframe, apply the wrench: one physics step."""
        cid = self._cid
        body = self._body
        (px, py, pz), (qx, qy, qz, qw) = self._get_pose(body, physicsClientId=cid)
        (vx, vy, vz), (wx, wy, wz) = self._get_vel(body, physicsClientId=cid)
        r = rotation_from_quaternion(qx, qy, qz, qw)
        commands = self._controller.step(r, px, py, pz, vx, vy, vz, wx, wy, wz)
        force, torque = self._airframe.wrench(r, self._motors.step(commands), vx, vy, vz)
        fx, fy, fz = force
        twx, twy, twz = torque
        # One cheap check guards the physics: any NaN/inf makes the sum non-finite.
        if not math.isfinite(fx + fy + fz + twx + twy + twz):
            raise FloatingPointError(f"non-finite wrench for body {body}: force {force}, torque {torque}")
        wf = self._world_frame
        self._apply_force(body, -1, force, (px, py, pz), wf, physicsClientId=cid)
        self._apply_torque(body, -1, torque, wf, physicsClientId=cid)


class QuadrotorWorld:
    """A pybullet DIRECT world holding any number of quadrotors.

    Parameters
    ----------
    physics_hz : int, optional
        Physics (and attitude loop) rate [Hz], 60..10000; default 240, the
        pybullet default time step.
    position_loop_hz : float, optional
        Rate of the outer position loop [Hz], default 60; rounded to an
        integer divider of ``physics_hz`` (at least 1).
    ground_plane : bool, optional
        Add a static collision plane at z = 0 (default False: free flight,
        cheaper, and the vehicles never need to land here).

    Notes
    -----
    The world owns its pybullet client; call :meth:`close` (or use it as a
    context manager) to disconnect.  Gravity is -9.81 m/s^2 along world z.
    """

    def __init__(
        self,
        physics_hz: int = 240,
        position_loop_hz: float = 60.0,
        ground_plane: bool = False,
    ) -> None:
        if isinstance(physics_hz, bool) or not isinstance(physics_hz, (int, np.integer)):
            raise ValueError(f"physics_hz must be an integer in [60, 10000], got {physics_hz!r}")
        if not 60 <= int(physics_hz) <= 10000:
            raise ValueError(f"physics_hz must be in [60, 10000], got {physics_hz!r}")
        plh = float(position_loop_hz)
        if not math.isfinite(plh) or not 0.0 < plh <= float(physics_hz):
            raise ValueError(f"position_loop_hz must be in (0, physics_hz={physics_hz}], got {position_loop_hz!r}")
        self._hz = int(physics_hz)
        self._dt = 1.0 / self._hz
        self._divider = max(1, int(math.floor(self._hz / plh + 0.5)))
        self._vehicles: list[Quadrotor] = []
        self._steps = 0
        self._cid: int | None = p.connect(p.DIRECT)
        if self._cid < 0:
            raise RuntimeError("pybullet.connect(DIRECT) failed")
        cid = self._cid
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        p.setTimeStep(self._dt, physicsClientId=cid)
        if ground_plane:
            plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
            p.createMultiBody(0.0, plane, physicsClientId=cid)
        self._step_sim = p.stepSimulation

    # ------------------------------------------------------------------ API
    @property
    def client_id(self) -> int:
        """pybullet physics client id."""
        if self._cid is None:
            raise RuntimeError("QuadrotorWorld is closed")
        return self._cid

    @property
    def dt(self) -> float:
        """Physics time step [s]."""
        return self._dt

    @property
    def physics_hz(self) -> int:
        """Physics rate [Hz]."""
        return self._hz

    @property
    def time(self) -> float:
        """Simulated time since creation [s] (steps * dt)."""
        return self._steps * self._dt

    @property
    def vehicles(self) -> tuple[Quadrotor, ...]:
        """Vehicles in creation order."""
        return tuple(self._vehicles)

    def add_vehicle(
        self,
        params: QuadrotorParams,
        initial_position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 1.0),
    ) -> Quadrotor:
        """Create a quadrotor at rest, level, with rotors at hover speed.

        Parameters
        ----------
        params : QuadrotorParams
            Airframe and controller parameters (e.g. ``get_profile(...)``).
        initial_position : sequence of 3 floats, optional
            Initial world position [m]; also the initial position setpoint.

        Returns
        -------
        Quadrotor
            The new vehicle.

        Raises
        ------
        ValueError
            If ``params`` is not a QuadrotorParams or the position is not
            three finite floats.
        """
        if not isinstance(params, QuadrotorParams):
            raise ValueError(f"params must be a QuadrotorParams, got {type(params).__name__}")
        pos = _finite_vec3("initial_position", initial_position)
        cid = self.client_id
        # Sphere collision shape sized like the airframe; inertia is then set explicitly.
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=params.arm_length + 0.02, physicsClientId=cid)
        body = p.createMultiBody(
            baseMass=params.mass,
            baseCollisionShapeIndex=col,
            basePosition=pos,
            baseOrientation=(0.0, 0.0, 0.0, 1.0),
            physicsClientId=cid,
        )
        # Default damping would add unmodelled drag; our drag model is explicit.
        # Bullet puts bodies at rest to sleep after ~2 s, and applied forces do
        # not wake them: a hovering UAV would freeze in place for good.
        p.changeDynamics(
            body,
            -1,
            localInertiaDiagonal=(params.ixx, params.iyy, params.izz),
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=cid,
        )
        # The fleet tracks one shared reference (paper Sec. VI) while the UAVs
        # are "networked in far distance": they must not collide with each
        # other in this shared world, so bodies do not collide at all.
        p.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=cid)
        quad = Quadrotor(self, body, params, pos, self._dt, self._divider)
        self._vehicles.append(quad)
        return quad

    def step(self, n: int = 1) -> None:
        """Advance the world ``n`` physics steps.

        Each step runs every vehicle's controller (which applies its force and
        torque) and then a single ``stepSimulation`` for the whole world.

        Parameters
        ----------
        n : int, optional
            Number of physics steps, >= 0 (default 1).
        """
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n!r}")
        cid = self.client_id
        step_sim = self._step_sim
        controls = [v._control_step for v in self._vehicles]
        for _ in range(n):
            for ctrl in controls:
                ctrl()
            step_sim(physicsClientId=cid)
        self._steps += n

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self._cid is not None:
            try:
                p.disconnect(physicsClientId=self._cid)
            finally:
                self._cid = None
                self._vehicles.clear()

    def __enter__(self) -> QuadrotorWorld:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        # Best effort: a leaked DIRECT client keeps its memory until exit.
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have torn down pybullet
            pass
