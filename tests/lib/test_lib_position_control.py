"""Unit tests for mavfc.lib.position_control (paper PID and PX4-like cascade, horizontal only).

Closed-loop tests pair each horizontal strategy with its altitude strategy, as the module does:
the one vertical loop gives ``thr_z``, the horizontal strategy turns it into the collective."""

from __future__ import annotations

import math

import pytest

from mavfc.frames import GRAVITY_M_S2 as G
from mavfc.frames import Vec3, q_from_euler, q_rotate
from mavfc.lib.altitude_control import CascadeAltitudeControl, PaperAltitudeControl
from mavfc.lib.position_control import (
    POSITION_CONTROLLERS,
    CascadePositionControl,
    PaperPositionControl,
    PositionController,
)
from mavfc.lib.thrust_vector import attitude_from_acceleration

EXACT = 1e-12
NAN = math.nan
NAN3: Vec3 = (NAN, NAN, NAN)
ZERO3: Vec3 = (0.0, 0.0, 0.0)
DT = 0.01  # 100 Hz position loop
HOVER = 0.5
POS_TOL = 0.02  # m, steady state on an ideal plant
TILT_TOL = 1e-9  # rad, limit enforcement is exact
CLASSES = [PaperPositionControl, CascadePositionControl]


def _tilt(roll: float, pitch: float) -> float:
    return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))


class PointMass:
    """Point-mass plant: specific force = thrust/hover * g along -body z, plus gravity; the attitude
    follows the setpoint through a first-order lag (an ideal, fast attitude loop)."""

    def __init__(self, pos: Vec3 = ZERO3, vel: Vec3 = ZERO3, true_hover: float = HOVER,
                 tau: float = 0.05) -> None:
        self.pos = list(pos)
        self.vel = list(vel)
        self.roll = 0.0
        self.pitch = 0.0
        self.true_hover = true_hover
        self.tau = tau
        self.max_tilt = 0.0

    def step(self, roll_sp: float, pitch_sp: float, thrust: float, yaw: float, dt: float) -> None:
        a = dt / (self.tau + dt)
        self.roll += a * (roll_sp - self.roll)
        self.pitch += a * (pitch_sp - self.pitch)
        self.max_tilt = max(self.max_tilt, _tilt(self.roll, self.pitch))
        bz = q_rotate(q_from_euler(self.roll, self.pitch, yaw), (0.0, 0.0, 1.0))
        f = thrust / self.true_hover * G
        acc = (-f * bz[0], -f * bz[1], -f * bz[2] + G)
        for i in range(3):
            self.vel[i] += acc[i] * dt
            self.pos[i] += self.vel[i] * dt


def _vertical_for(ctrl: PositionController) -> PaperAltitudeControl | CascadeAltitudeControl:
    if isinstance(ctrl, PaperPositionControl):
        # the paper's own altitude gains integrate over minutes (Ki 0.0065); these are the gains the
        # paper position law's former z PID had at hover 0.5, so the hover-error test runs in 30 s
        alt: PaperAltitudeControl | CascadeAltitudeControl = PaperAltitudeControl(0.2, 0.05, 0.16)
    else:
        alt = CascadeAltitudeControl()
    alt.set_hover_thrust(HOVER)
    return alt


def _fly(ctrl: PositionController, plant: PointMass, pos_sp, vel_sp=NAN3, yaw: float = 0.0,
         seconds: float = 15.0, pos_sp_fn=None) -> PointMass:
    alt = _vertical_for(ctrl)
    for k in range(int(seconds / DT)):
        sp = pos_sp_fn(k * DT) if pos_sp_fn else pos_sp
        thr_z = alt.update(plant.pos[2], plant.vel[2], sp[2], vel_sp[2], DT, ctrl.vertical_saturation)
        out = ctrl.update(tuple(plant.pos), tuple(plant.vel), sp, vel_sp, yaw, DT, thr_z)
        plant.step(*out, yaw, DT)
    return plant


def _make(cls) -> PositionController:
    c = cls()
    c.set_hover_thrust(HOVER)
    return c


# ---------------------------------------------------------------- shared


def test_registry_and_protocol():
    assert POSITION_CONTROLLERS == {0: PaperPositionControl, 1: CascadePositionControl}
    for cls in POSITION_CONTROLLERS.values():
        assert isinstance(cls(), PositionController)


@pytest.mark.parametrize("cls", CLASSES)
def test_zero_case_hovers(cls):
    # GIVEN the vehicle at rest on its setpoint / WHEN updated / THEN level, hover thrust, no NaN
    ctrl = _make(cls)
    for _ in range(50):
        out = ctrl.update(ZERO3, ZERO3, ZERO3, ZERO3, 0.0, DT, HOVER)
    assert out == pytest.approx((0.0, 0.0, HOVER), abs=EXACT)
    # AND with every setpoint unset (NaN: hold zero velocity)
    assert ctrl.update(ZERO3, ZERO3, NAN3, NAN3, 0.0, DT, HOVER) == pytest.approx((0.0, 0.0, HOVER), abs=EXACT)


@pytest.mark.parametrize("cls", CLASSES)
def test_signs_at_yaw_zero(cls):
    # GIVEN the vehicle at the origin, heading north
    ctrl = _make(cls)
    # WHEN the target is 1 m north / THEN pitch nose-down (negative) to accelerate forward, no roll
    r, p, _ = ctrl.update(ZERO3, ZERO3, (1.0, 0.0, 0.0), NAN3, 0.0, DT, HOVER)
    assert p < -0.01 and r == pytest.approx(0.0, abs=EXACT)
    # WHEN the target is 1 m east / THEN roll right (positive)
    ctrl.reset()
    r, p, _ = ctrl.update(ZERO3, ZERO3, (0.0, 1.0, 0.0), NAN3, 0.0, DT, HOVER)
    assert r > 0.01 and p == pytest.approx(0.0, abs=EXACT)
    # WHEN the target is behind (south) / THEN nose up (positive pitch)
    ctrl.reset()
    _, p, _ = ctrl.update(ZERO3, ZERO3, (-1.0, 0.0, 0.0), NAN3, 0.0, DT, HOVER)
    assert p > 0.01
    # WHEN the vertical loop asks for more than hover thrust with no horizontal demand / THEN the
    # collective is exactly its demand: the vertical axis has no loop of its own here
    ctrl.reset()
    _, _, t = ctrl.update(ZERO3, ZERO3, ZERO3, NAN3, 0.0, DT, 0.7)
    assert t == pytest.approx(0.7, abs=EXACT)


@pytest.mark.parametrize("cls", CLASSES)
def test_signs_rotate_with_heading(cls):
    # GIVEN the vehicle heading east (yaw +90 deg) / WHEN the target is north (to its left)
    ctrl = _make(cls)
    r, p, _ = ctrl.update(ZERO3, ZERO3, (1.0, 0.0, 0.0), NAN3, math.pi / 2, DT, HOVER)
    # THEN it rolls left (negative) and does not pitch
    assert r < -0.01
    assert p == pytest.approx(0.0, abs=1e-12)


def test_attitude_from_acceleration_is_exact():
    # GIVEN a wanted acceleration of g tan(10 deg) forward-right at yaw 0.4 / WHEN mapped
    t = math.radians(10.0)
    yaw = 0.4
    d = (math.cos(yaw + 0.3), math.sin(yaw + 0.3))  # 0.3 rad right of the nose
    a = G * math.tan(t)
    roll, pitch, thrust, tan_t, vsat = attitude_from_acceleration(
        a * d[0], a * d[1], HOVER, yaw, math.tan(math.radians(45.0)), 0.0, 1.0, 0.3)
    # THEN the produced thrust vector points exactly along the wanted acceleration (+ gravity)
    bz = q_rotate(q_from_euler(roll, pitch, yaw), (0.0, 0.0, 1.0))
    assert _tilt(roll, pitch) == pytest.approx(t, abs=1e-12)
    assert (-bz[0], -bz[1]) == pytest.approx((math.sin(t) * d[0], math.sin(t) * d[1]), abs=1e-12)
    # AND the collective is tilt-compensated: hover / cos(tilt)
    assert thrust == pytest.approx(HOVER / math.cos(t), abs=1e-12)
    assert tan_t == pytest.approx(math.tan(t), abs=1e-12)
    assert vsat == 0


def test_attitude_from_acceleration_vertical_priority():
    # GIVEN a wanted climb at full thrust and a big horizontal acceleration
    roll, pitch, thrust, _, vsat = attitude_from_acceleration(
        5.0, 0.0, 1.2, 0.0, math.tan(math.radians(45.0)), 0.1, 1.0, 0.3)
    # THEN vertical gets sqrt(1 - 0.3^2) and horizontal the 0.3 margin, thrust at max, top flag
    assert thrust == pytest.approx(1.0, abs=1e-12)
    assert math.cos(_tilt(roll, pitch)) * thrust == pytest.approx(math.sqrt(1.0 - 0.09), abs=1e-12)
    assert vsat == 1
    # GIVEN a wanted descent below the minimum thrust / THEN min thrust, bottom flag
    _, _, thrust, _, vsat = attitude_from_acceleration(0.0, 0.0, -0.5, 0.0, 1.0, 0.1, 1.0, 0.3)
    assert thrust == pytest.approx(0.1, abs=EXACT)
    assert vsat == -1


@pytest.mark.parametrize("cls", CLASSES)
def test_tilt_limit_honoured(cls):
    # GIVEN a 20 deg tilt limit and a target 50 m away diagonally
    ctrl = _make(cls)
    limit = math.radians(20.0)
    ctrl.set_tilt_limit(limit)
    # WHEN updated / THEN the tilt sits exactly on the limit, in the right direction
    r, p, t = ctrl.update(ZERO3, ZERO3, (50.0, 50.0, 0.0), NAN3, 0.0, DT, HOVER)
    assert _tilt(r, p) == pytest.approx(limit, abs=TILT_TOL)
    assert r > 0.0 and p < 0.0
    # AND the thrust is compensated for the tilt so the vertical component stays at hover
    assert t * math.cos(limit) == pytest.approx(HOVER, abs=1e-6)
    # AND in closed loop the vehicle never exceeds it
    plant = _fly(ctrl, PointMass(), (20.0, 20.0, 0.0), seconds=10.0)
    assert plant.max_tilt <= limit + TILT_TOL


@pytest.mark.parametrize("cls", CLASSES)
def test_thrust_limits_and_vertical_saturation_flag(cls):
    # GIVEN thrust limits 0.2-0.8
    ctrl = _make(cls)
    ctrl.set_thrust_limits(0.2, 0.8)
    # WHEN the vertical loop asks beyond them / THEN the collective is clamped and the flag tells it
    _, _, t_up = ctrl.update(ZERO3, ZERO3, ZERO3, NAN3, 0.0, DT, 100.0)
    assert t_up == pytest.approx(0.8, abs=EXACT) and ctrl.vertical_saturation == 1
    _, _, t_down = ctrl.update(ZERO3, ZERO3, ZERO3, NAN3, 0.0, DT, -100.0)
    assert t_down == pytest.approx(0.2, abs=EXACT) and ctrl.vertical_saturation == -1
    ctrl.update(ZERO3, ZERO3, ZERO3, NAN3, 0.0, DT, 0.5)
    assert ctrl.vertical_saturation == 0
    with pytest.raises(ValueError):
        ctrl.set_thrust_limits(0.8, 0.2)


@pytest.mark.parametrize("cls", CLASSES)
def test_tilt_is_shaped_by_the_vertical_loops_thrust(cls):
    # GIVEN a target far north (tilt-limited demand) and a 45 deg limit
    def tilt_at(thr_z: float) -> tuple[float, float]:
        ctrl = _make(cls)
        ctrl.set_tilt_limit(math.radians(45.0))
        r, p, t = ctrl.update(ZERO3, ZERO3, (50.0, 0.0, 0.0), NAN3, 0.0, DT, thr_z)
        return _tilt(r, p), t

    # WHEN the vertical loop asks for hover / THEN the full tilt limit is available
    tilt_hover, _ = tilt_at(HOVER)
    assert tilt_hover == pytest.approx(math.radians(45.0), abs=TILT_TOL)
    # WHEN it asks for nearly full thrust / THEN vertical has priority: the horizontal gets the
    # 0.3 margin (MPC_THR_XY_MARG), so the tilt is what that thrust leaves, not the limit
    tilt_climb, t = tilt_at(0.98)
    assert t == pytest.approx(1.0, abs=EXACT)
    assert math.sin(tilt_climb) == pytest.approx(0.3, abs=1e-9)


@pytest.mark.parametrize("cls", CLASSES)
def test_closed_loop_converges_to_setpoint(cls):
    # GIVEN the vehicle at the origin and a setpoint 2 m north, 2 m east, 1 m up
    ctrl = _make(cls)
    sp = (2.0, 2.0, -1.0)
    # WHEN flown for 15 s on the point-mass plant
    plant = _fly(ctrl, PointMass(), sp)
    # THEN it holds the setpoint and is at rest
    assert plant.pos == pytest.approx(list(sp), abs=POS_TOL)
    assert plant.vel == pytest.approx([0.0, 0.0, 0.0], abs=POS_TOL)


@pytest.mark.parametrize("cls", CLASSES)
def test_integral_on_z_removes_hover_thrust_error(cls):
    # GIVEN the controller's hover estimate is 0.5 but the vehicle really needs 0.6
    ctrl = _make(cls)
    # WHEN holding the origin for 30 s
    plant = _fly(ctrl, PointMass(true_hover=0.6), ZERO3, seconds=30.0)
    # THEN the altitude error vanishes (integral action)
    altitude_tol = 0.01
    assert plant.pos[2] == pytest.approx(0.0, abs=altitude_tol)


@pytest.mark.parametrize("cls", CLASSES)
def test_velocity_controlled_axis(cls):
    # GIVEN pos_sp NaN on x and a velocity setpoint of 1 m/s north, position hold on y, z
    ctrl = _make(cls)
    # WHEN flown for 15 s
    plant = _fly(ctrl, PointMass(), (NAN, 0.0, 0.0), vel_sp=(1.0, NAN, NAN))
    # THEN x moves at 1 m/s, y and z are held
    vel_tol = 0.01
    assert plant.vel[0] == pytest.approx(1.0, abs=vel_tol)
    assert plant.pos[1] == pytest.approx(0.0, abs=POS_TOL)
    assert plant.pos[2] == pytest.approx(0.0, abs=POS_TOL)


@pytest.mark.parametrize("cls", CLASSES)
def test_all_nan_setpoint_holds_zero_velocity(cls):
    # GIVEN a vehicle moving at 2 m/s east and 1 m/s down with no setpoint at all
    ctrl = _make(cls)
    plant = _fly(ctrl, PointMass(vel=(0.0, 2.0, 1.0)), NAN3, seconds=25.0)
    # WHEN / THEN it brakes to a stop (the cascade's PX4-default velocity PI has a ~4 s slow mode)
    assert plant.vel == pytest.approx([0.0, 0.0, 0.0], abs=0.01)


@pytest.mark.parametrize("cls", CLASSES)
def test_velocity_feedforward_reduces_tracking_lag(cls):
    # GIVEN a setpoint moving north at 1 m/s
    def lag(with_ff: bool) -> float:
        ctrl = _make(cls)
        plant = _fly(ctrl, PointMass(), None, vel_sp=(1.0, 0.0, 0.0) if with_ff else NAN3,
                     seconds=15.0, pos_sp_fn=lambda t: (1.0 * t, 0.0, 0.0))
        return abs(15.0 - DT - plant.pos[0])

    # WHEN tracked with and without the velocity feed-forward
    # THEN the feed-forward removes most of the lag
    without = lag(False)
    with_ff = lag(True)
    assert with_ff < 0.2 * without
    assert with_ff < 0.05


def test_cascade_velocity_limits():
    # GIVEN a 2 m/s horizontal limit (the vertical limits belong to the altitude strategy)
    ctrl = _make(CascadePositionControl)
    ctrl.set_velocity_limits(2.0)
    # WHEN a far target is commanded / THEN the velocity setpoint is limited
    ctrl.update(ZERO3, ZERO3, (100.0, 100.0, -100.0), NAN3, 0.0, DT, HOVER)
    vx, vy = ctrl.velocity_setpoint
    assert math.hypot(vx, vy) == pytest.approx(2.0, abs=EXACT)
    # AND in flight the vehicle does not exceed them (small overshoot of the velocity loop)
    plant = PointMass()
    peak = 0.0
    for _ in range(int(10.0 / DT)):
        out = ctrl.update(tuple(plant.pos), tuple(plant.vel), (30.0, 0.0, 0.0), NAN3, 0.0, DT, HOVER)
        plant.step(*out, 0.0, DT)
        plant.pos[2] = plant.vel[2] = 0.0  # height held by the (absent) vertical loop
        peak = max(peak, math.hypot(plant.vel[0], plant.vel[1]))
    assert peak < 2.0 * 1.1


def test_cascade_feedforward_yields_to_position_correction_at_the_speed_limit():
    # GIVEN a 2 m/s limit, a position error asking 1.9 m/s east and a 5 m/s north feed-forward
    ctrl = _make(CascadePositionControl)
    ctrl.set_velocity_limits(2.0)
    ctrl.set_position_gains(1.0)
    ctrl.update(ZERO3, ZERO3, (0.0, 1.9, 0.0), (5.0, 0.0, 0.0), 0.0, DT, HOVER)
    vx, vy = ctrl.velocity_setpoint
    # WHEN limited / THEN the correction is kept whole and the feed-forward fills the rest
    assert vy == pytest.approx(1.9, abs=EXACT)
    assert math.hypot(vx, vy) == pytest.approx(2.0, abs=1e-12)


def test_cascade_horizontal_anti_windup_when_tilt_limited():
    # GIVEN a 10 deg tilt limit and a vehicle that cannot move (held by a tether, say) while a
    # target 30 m north asks for the 3 m/s velocity limit: the acceleration is tilt-limited
    ctrl = _make(CascadePositionControl)
    ctrl.set_tilt_limit(math.radians(10.0))
    ctrl.set_velocity_limits(3.0)
    for _ in range(int(10.0 / DT)):
        ctrl.update(ZERO3, ZERO3, (30.0, 0.0, 0.0), NAN3, 0.0, DT, HOVER)
    # WHEN 10 s have passed / THEN the integrator has not wound towards the error (it would sit at
    # the 1 g cap without anti-windup); PX4's tracking anti-windup settles it where the
    # unsaturated command exceeds the limit by kp_v * e / 2: I = a_lim - kp_v * e / 2
    a_lim = G * math.tan(math.radians(10.0))
    kp_v, e = 1.8, 3.0
    arw_tol = 0.05  # m/s^2: the produced acceleration is g tan(tilt), the wanted one ignores thrust
    assert ctrl.integrator[0] == pytest.approx(a_lim - kp_v * e / 2.0, abs=arw_tol)
    assert ctrl.integrator[0] < 0.0


def test_cascade_tilt_limited_transit_arrives_cleanly():
    # GIVEN a 10 deg tilt limit and a 30 m transit at up to 3 m/s
    ctrl = _make(CascadePositionControl)
    ctrl.set_tilt_limit(math.radians(10.0))
    ctrl.set_velocity_limits(3.0)
    plant = PointMass()
    overshoot = 0.0
    # WHEN flown for 30 s
    for _ in range(int(30.0 / DT)):
        out = ctrl.update(tuple(plant.pos), tuple(plant.vel), (30.0, 0.0, 0.0), NAN3, 0.0, DT, HOVER)
        plant.step(*out, 0.0, DT)
        overshoot = max(overshoot, plant.pos[0] - 30.0)
    # THEN the overshoot is small and the vehicle settles on the target
    assert overshoot < 0.5
    assert plant.pos[0] == pytest.approx(30.0, abs=POS_TOL)


@pytest.mark.parametrize("cls", CLASSES)
def test_yawed_vehicle_converges(cls):
    # GIVEN a vehicle heading 135 deg / WHEN flown to (2, -1, -0.5) / THEN it gets there
    ctrl = _make(cls)
    plant = _fly(ctrl, PointMass(), (2.0, -1.0, -0.5), yaw=math.radians(135.0))
    assert plant.pos == pytest.approx([2.0, -1.0, -0.5], abs=POS_TOL)


@pytest.mark.parametrize("cls", CLASSES)
def test_non_finite_inputs_return_previous_output(cls):
    # GIVEN a running controller
    ctrl = _make(cls)
    last = ctrl.update((0.1, 0.0, 0.0), ZERO3, (1.0, 1.0, 0.0), NAN3, 0.0, DT, HOVER)
    integ = ctrl.integrator
    # WHEN the position is NaN, the yaw is NaN, or dt is invalid / THEN the last output, no state change
    assert ctrl.update((NAN, 0.0, 0.0), ZERO3, (1.0, 1.0, 0.0), NAN3, 0.0, DT, HOVER) == pytest.approx(last)
    assert ctrl.update((0.1, 0.0, 0.0), ZERO3, (1.0, 1.0, 0.0), NAN3, NAN, DT, HOVER) == last
    assert ctrl.update((0.1, 0.0, 0.0), ZERO3, (1.0, 1.0, 0.0), NAN3, 0.0, 0.0, HOVER) == last
    # AND a non-finite vertical demand gives the last output too
    assert ctrl.update((0.1, 0.0, 0.0), ZERO3, (1.0, 1.0, 0.0), NAN3, 0.0, DT, NAN) == pytest.approx(last)
    assert ctrl.integrator == integ
