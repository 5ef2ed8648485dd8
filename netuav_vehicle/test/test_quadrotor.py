"""Tests of the pybullet quadrotor flown by its cascaded controller (the loops alone: test_controllers.py).

Oracles are physical expectations and closed forms (hover speed
sqrt(m g / (4 kf)) evaluated by hand), never the controller's own code.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest

from netuav_vehicle.profiles import PROFILES, PIDGains, QuadrotorParams, get_profile
from netuav_vehicle.quadrotor import Quadrotor, QuadrotorWorld

HZ = 240
AGILE = "crazyflie_agile"
SLUGGISH = "crazyflie_sluggish"


@pytest.fixture
def world() -> Iterator[QuadrotorWorld]:
    with QuadrotorWorld(physics_hz=HZ) as w:
        yield w


def _step_response(
    world: QuadrotorWorld, quad: Quadrotor, target: tuple[float, float, float], seconds: float
) -> np.ndarray:
    """Set a setpoint, record the state at every physics step: rows (t, x, y, z, r, p, y)."""
    quad.set_position_setpoint(*target)
    rows = []
    for k in range(int(seconds * HZ)):
        world.step()
        s = quad.state()
        rows.append(((k + 1) / HZ, *s.position, *s.attitude))
    return np.array(rows)


def _settling_time(t: np.ndarray, y: np.ndarray, target: float, band: float) -> float:
    """Last time |y - target| exceeded band * |step| (step from y[0])."""
    tol = band * abs(target - y[0]) if target != y[0] else band
    outside = np.nonzero(np.abs(y - target) > tol)[0]
    return 0.0 if outside.size == 0 else float(t[outside[-1]])


def test_hover_holds_altitude(world: QuadrotorWorld) -> None:
    quad = world.add_vehicle(get_profile(AGILE), (0.3, -0.2, 1.0))
    world.step(5 * HZ)
    s = quad.state()
    assert abs(s.position[2] - 1.0) < 0.02
    assert math.hypot(s.position[0] - 0.3, s.position[1] + 0.2) < 1e-3
    assert np.all(np.abs(s.attitude) < 1e-3)
    assert np.all(np.abs(s.velocity) < 1e-3)


@pytest.mark.parametrize(
    ("profile", "hover_rpm_by_hand"),
    [
        # sqrt(0.027 * 9.81 / (4 * 3.16e-10)) = sqrt(2.0955e8)
        (AGILE, 14476.0),
        # 20 % payload: sqrt(0.0324 * 9.81 / (4 * 3.16e-10)) = sqrt(2.5146e8)
        (SLUGGISH, 15858.0),
    ],
)
def test_hover_rpm_matches_closed_form(world: QuadrotorWorld, profile: str, hover_rpm_by_hand: float) -> None:
    quad = world.add_vehicle(get_profile(profile), (0.0, 0.0, 1.0))
    # Climb 0.5 m and settle, so the rotors leave their initial hover speed.
    quad.set_position_setpoint(0.0, 0.0, 1.5)
    peak = 0.0
    for _ in range(HZ // 4):
        world.step()
        peak = max(peak, *quad.motor_rpm)
    assert peak > 1.05 * hover_rpm_by_hand  # the rotors really sped up
    world.step(8 * HZ)
    assert abs(quad.state().position[2] - 1.5) < 0.01
    for rpm in quad.motor_rpm:
        assert rpm == pytest.approx(hover_rpm_by_hand, rel=0.02)


def test_x_step_settles_and_attitude_stays_small(world: QuadrotorWorld) -> None:
    quad = world.add_vehicle(get_profile(AGILE), (0.0, 0.0, 1.0))
    r = _step_response(world, quad, (1.0, 0.0, 1.0), 5.0)
    t, x, y, z, roll, pitch = r[:, 0], r[:, 1], r[:, 2], r[:, 3], r[:, 4], r[:, 5]
    assert np.all(np.isfinite(r))
    assert _settling_time(t, x, 1.0, 0.05) < 3.0
    assert abs(x[-1] - 1.0) < 0.01
    assert np.max(np.abs(y)) < 0.01
    assert np.max(np.abs(z - 1.0)) < 0.05
    assert np.max(np.abs(roll)) < 0.05
    assert np.max(np.abs(pitch)) < 0.6
    # REP-103 (FLU body, ENU world): accelerating towards +x needs the nose
    # down, i.e. positive pitch (R_y(theta) e_z = (sin theta, 0, cos theta)).
    early = t < 0.3
    assert np.max(pitch[early]) > 0.1


def test_y_step_rolls_negative(world: QuadrotorWorld) -> None:
    quad = world.add_vehicle(get_profile(AGILE), (0.0, 0.0, 1.0))
    r = _step_response(world, quad, (0.0, 1.0, 1.0), 4.0)
    t, y, roll, pitch = r[:, 0], r[:, 2], r[:, 4], r[:, 5]
    # R_x(phi) e_z = (0, -sin phi, cos phi): moving to +y needs negative roll.
    assert np.min(roll[t < 0.3]) < -0.1
    assert np.max(np.abs(pitch)) < 0.05
    assert abs(y[-1] - 1.0) < 0.02


def test_step_with_yaw_goes_the_right_way(world: QuadrotorWorld) -> None:
    quad = world.add_vehicle(get_profile(AGILE), (0.0, 0.0, 1.0))
    quad.set_yaw_setpoint(math.pi / 2)
    world.step(3 * HZ)
    s = quad.state()
    assert s.attitude[2] == pytest.approx(math.pi / 2, abs=0.01)
    assert np.linalg.norm(s.position - (0.0, 0.0, 1.0)) < 0.02
    # Facing north (body x = world y); a world +x step must still go to +x.
    r = _step_response(world, quad, (1.0, 0.0, 1.0), 4.0)
    assert abs(r[-1, 1] - 1.0) < 0.02 and abs(r[-1, 2]) < 0.02
    assert r[-1, 6] == pytest.approx(math.pi / 2, abs=0.01)


def test_profiles_differ_visibly_on_the_same_step() -> None:
    figures = {}
    for name in (AGILE, SLUGGISH):
        with QuadrotorWorld(physics_hz=HZ) as w:
            quad = w.add_vehicle(get_profile(name), (0.0, 0.0, 1.0))
            r = _step_response(w, quad, (1.0, 0.0, 1.0), 8.0)
        t, x = r[:, 0], r[:, 1]
        assert np.all(np.isfinite(r))
        assert abs(x[-1] - 1.0) < 0.02  # both eventually get there
        figures[name] = (_settling_time(t, x, 1.0, 0.05), float(np.max(x) - 1.0))
    ts_a, os_a = figures[AGILE]
    ts_s, os_s = figures[SLUGGISH]
    # They differ in speed; both are well damped, because an oscillating UAV
    # under the planner's integrator model keeps a limit cycle going.
    assert ts_s - ts_a > 1.5  # seconds
    assert os_a < 0.03 and os_s < 0.05  # of the 1 m step


def test_two_vehicles_share_one_world(world: QuadrotorWorld) -> None:
    qa = world.add_vehicle(get_profile(AGILE), (0.0, 0.0, 1.0))
    qs = world.add_vehicle(get_profile(SLUGGISH), (2.0, 0.0, 1.0))
    qa.set_position_setpoint(0.5, 0.5, 1.0)
    qs.set_position_setpoint(2.5, -0.5, 1.2)
    world.step(8 * HZ)
    assert np.linalg.norm(qa.state().position - (0.5, 0.5, 1.0)) < 0.02
    assert np.linalg.norm(qs.state().position - (2.5, -0.5, 1.2)) < 0.02
    assert world.vehicles == (qa, qs)
    assert world.time == pytest.approx(8.0)


@pytest.mark.parametrize(
    "bad",
    [
        (math.nan, 0.0, 1.0),
        (0.0, math.inf, 1.0),
        (0.0, 0.0, -math.inf),
    ],
)
def test_rejects_non_finite_setpoints(world: QuadrotorWorld, bad: tuple[float, ...]) -> None:
    quad = world.add_vehicle(get_profile(AGILE), (0.0, 0.0, 1.0))
    quad.set_position_setpoint(0.1, 0.2, 1.1)
    with pytest.raises(ValueError, match="setpoint"):
        quad.set_position_setpoint(*bad)
    with pytest.raises(ValueError, match="feed-forward"):
        quad.set_position_setpoint(0.0, 0.0, 1.0, math.nan)
    with pytest.raises(ValueError, match="yaw"):
        quad.set_yaw_setpoint(math.nan)
    assert quad.position_setpoint == (0.1, 0.2, 1.1)  # unchanged
    world.step(HZ)
    assert np.all(np.isfinite(quad.state().position))


def test_add_vehicle_validation(world: QuadrotorWorld) -> None:
    with pytest.raises(ValueError, match="initial_position"):
        world.add_vehicle(get_profile(AGILE), (0.0, math.nan, 1.0))
    with pytest.raises(ValueError, match="initial_position"):
        world.add_vehicle(get_profile(AGILE), (0.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="params"):
        world.add_vehicle("crazyflie_agile", (0.0, 0.0, 1.0))  # type: ignore[arg-type]


def test_world_validation_and_close() -> None:
    with pytest.raises(ValueError, match="physics_hz"):
        QuadrotorWorld(physics_hz=0)
    with pytest.raises(ValueError, match="position_loop_hz"):
        QuadrotorWorld(position_loop_hz=math.nan)
    w = QuadrotorWorld(physics_hz=480, ground_plane=True)
    assert w.dt == pytest.approx(1.0 / 480)
    w.close()
    w.close()  # idempotent
    with pytest.raises(RuntimeError):
        w.step()


def test_get_profile_and_params_validation() -> None:
    assert set(PROFILES) == {AGILE, SLUGGISH}
    assert get_profile(AGILE).mass == 0.027
    assert get_profile(SLUGGISH).mass == pytest.approx(0.0324)
    with pytest.raises(ValueError, match="crazyflie_agile.*crazyflie_sluggish"):
        get_profile("nope")
    base = get_profile(AGILE)
    with pytest.raises(ValueError, match="mass"):
        dataclasses.replace(base, mass=-1.0)
    with pytest.raises(ValueError, match="motor_time_constant"):
        dataclasses.replace(base, motor_time_constant=math.nan)
    with pytest.raises(ValueError, match="max_rpm"):
        dataclasses.replace(base, max_rpm=10000.0)  # below the 14476 rpm hover speed
    with pytest.raises(ValueError, match="max_tilt"):
        dataclasses.replace(base, max_tilt=2.0)
    with pytest.raises(ValueError, match="kp"):
        PIDGains(kp=-1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.mass = 1.0  # type: ignore[misc]
    assert isinstance(base, QuadrotorParams)
