"""Unit tests for mavfc.lib.attitude_control (both strategies), PX4 AttitudeControlTest style."""

from __future__ import annotations

import math
import struct

import pytest

from mavfc.frames import Quat, Vec3, euler_from_q, q_from_euler, q_mul, q_normalize, q_rotate, wrap_pi
from mavfc.lib.attitude_control import (
    ATTITUDE_CONTROLLERS,
    AttitudeController,
    EulerAttitudeControl,
    QuaternionAttitudeControl,
)

EXACT = 1e-12
NAN = math.nan
DT = 0.01
CONVERGED_RAD = 1e-4  # attitude error after convergence
MAX_ITERATIONS = 500  # 5 s at 100 Hz: yaw (kp 2.8) needs ln(1e4) / 2.8 = 3.3 s from 1 rad; measured 280-390
KINEMATIC_TOL = 1e-6  # finite-difference Euler rates vs commanded (rad/s)
CLASSES = [EulerAttitudeControl, QuaternionAttitudeControl]


def _integrate(q: Quat, w: Vec3, dt: float) -> Quat:
    """Ideal rate integrator: rotate by the body rates for dt (exact for constant rates)."""
    wx, wy, wz = w
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n == 0.0:
        return q
    s = math.sin(0.5 * n * dt) / n
    return q_normalize(q_mul(q, (math.cos(0.5 * n * dt), wx * s, wy * s, wz * s)))


def _angle_between(a: Quat, b: Quat) -> float:
    d = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, d))


@pytest.mark.parametrize("cls", CLASSES)
def test_zero_case(cls):
    # GIVEN level attitude and a level setpoint with heading 0
    ctrl = cls()
    # WHEN updated / THEN zero rates, also with heading control off
    assert ctrl.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)
    assert ctrl.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, NAN, 0.0) == (0.0, 0.0, 0.0)
    assert ctrl.update((1.0, 0.0, 0.0, 0.0), NAN, NAN, NAN, NAN) == (0.0, 0.0, 0.0)


def test_registry_and_protocol():
    # GIVEN the registry / THEN it holds both strategies by id and each satisfies the Protocol
    assert ATTITUDE_CONTROLLERS == {0: EulerAttitudeControl, 1: QuaternionAttitudeControl}
    for cls in ATTITUDE_CONTROLLERS.values():
        assert isinstance(cls(), AttitudeController)


@pytest.mark.parametrize("cls", CLASSES)
def test_small_error_signs_and_gains(cls):
    # GIVEN gains (2, 3, 1) and a level vehicle at heading 0
    ctrl = cls()
    ctrl.set_gains(2.0, 3.0, 1.0)
    small = 1e-3
    level = (1.0, 0.0, 0.0, 0.0)
    # WHEN asked for a small positive roll / pitch / yaw
    p, _, _ = ctrl.update(level, small, 0.0, 0.0, 0.0)
    _, q, _ = ctrl.update(level, 0.0, small, 0.0, 0.0)
    _, _, r = ctrl.update(level, 0.0, 0.0, small, 0.0)
    # THEN positive body rates (right side down, nose up, nose right) of kp * error
    small_angle_tol = 1e-8
    assert p == pytest.approx(2.0 * small, abs=small_angle_tol)
    assert q == pytest.approx(3.0 * small, abs=small_angle_tol)
    assert r == pytest.approx(1.0 * small, abs=small_angle_tol)


@pytest.mark.parametrize("cls", CLASSES)
def test_antipodal_quaternion_gives_same_output(cls):
    # GIVEN an arbitrary attitude and setpoint
    ctrl = cls()
    q = q_from_euler(0.4, -0.3, 2.0)
    neg = (-q[0], -q[1], -q[2], -q[3])
    for args in ((0.1, 0.2, -2.5, 0.3), (-0.5, 0.1, NAN, -0.2)):
        # WHEN fed q and -q / THEN the same rate setpoint
        assert ctrl.update(neg, *args) == pytest.approx(ctrl.update(q, *args), abs=EXACT)


START_GOAL = [
    ((0.0, 0.0, 0.0), (0.3, -0.2, 1.0)),
    ((0.5, -0.3, 1.0), (0.0, 0.0, 0.0)),
    ((-1.0, 0.6, -2.5), (0.2, 0.1, 2.9)),  # heading error across +-pi
    ((2.5, 0.2, 3.0), (-0.1, 0.0, -3.0)),  # nearly inverted start
    ((0.0, 0.0, 0.0), (0.0, 0.0, math.pi - 0.01)),  # pure 180 deg turn
]


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize(("start", "goal"), START_GOAL)
def test_converges_with_ideal_rate_integrator_and_antipodal_flips(cls, start, goal):
    # GIVEN a start attitude, a goal attitude and an ideal rate integrator
    ctrl = cls()
    q = q_from_euler(*start)
    q_goal = q_from_euler(*goal)
    err = _angle_between(q, q_goal)
    # WHEN the loop runs, with the state quaternion sign flipped every step (PX4's unwinding test)
    steps = 0
    while err >= CONVERGED_RAD and steps < MAX_ITERATIONS:
        rates = ctrl.update(q, goal[0], goal[1], goal[2], 0.0)
        q = _integrate(q, rates, DT)
        q = (-q[0], -q[1], -q[2], -q[3])
        err = _angle_between(q, q_goal)
        steps += 1
    # THEN it converges within the iteration budget (a sign flip must not make it unwind)
    assert err < CONVERGED_RAD, f"{cls.__name__} stuck at {math.degrees(err):.3f} deg after {steps} steps"


@pytest.mark.parametrize(("start", "goal"), START_GOAL)
def test_quaternion_error_never_grows(start, goal):
    # GIVEN the quaternion controller / WHEN converging / THEN the attitude error is monotone
    ctrl = QuaternionAttitudeControl()
    q = q_from_euler(*start)
    q_goal = q_from_euler(*goal)
    prev = _angle_between(q, q_goal)
    for _ in range(300):
        q = _integrate(q, ctrl.update(q, goal[0], goal[1], goal[2], 0.0), DT)
        q = (-q[0], -q[1], -q[2], -q[3])
        err = _angle_between(q, q_goal)
        assert err <= prev + 1e-9
        prev = err


def _thrust_axis_error(q: Quat, goal: Vec3) -> float:
    a = q_rotate(q, (0.0, 0.0, 1.0))
    b = q_rotate(q_from_euler(*goal), (0.0, 0.0, 1.0))
    return math.acos(max(-1.0, min(1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2])))


def _tilt_error_after(yaw_goal: float, steps: int) -> float:
    ctrl = QuaternionAttitudeControl()
    q = (1.0, 0.0, 0.0, 0.0)
    goal = (0.4, 0.3, yaw_goal)
    for _ in range(steps):
        q = _integrate(q, ctrl.update(q, *goal, 0.0), DT)
    return _thrust_axis_error(q, goal)


def test_quaternion_tilt_priority_yaw_error_barely_slows_tilt():
    # GIVEN the same tilt step (roll 0.4, pitch 0.3) with no, a 1.5 rad and a 3 rad heading error
    steps = 20  # 0.2 s: the tilt error is about a third of its start value
    no_yaw = _tilt_error_after(0.0, steps)
    some_yaw = _tilt_error_after(1.5, steps)
    big_yaw = _tilt_error_after(3.0, steps)
    # WHEN / THEN the thrust axis converges almost as if there were no yaw error (tilt priority);
    # (the Euler controller's tilt error triples in the 3 rad case)
    assert no_yaw < math.radians(8.0)
    assert some_yaw < 1.05 * no_yaw
    assert big_yaw < 1.3 * no_yaw


def test_quaternion_yaw_weight_compensated_small_error_gain():
    # GIVEN kp_yaw = 2 and yaw weight 0.25 / WHEN a small yaw error / THEN r = kp_yaw * error
    ctrl = QuaternionAttitudeControl()
    ctrl.set_gains(6.0, 6.0, 2.0)
    ctrl.set_yaw_weight(0.25)
    _, _, r = ctrl.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 1e-3, 0.0)
    assert r == pytest.approx(2.0e-3, rel=1e-3)
    assert ctrl.yaw_weight == 0.25


@pytest.mark.parametrize("cls", CLASSES)
def test_rate_limits_clamp_each_axis(cls):
    # GIVEN limits of 1 rad/s (roll/pitch) and 0.5 rad/s (yaw) / WHEN big errors
    ctrl = cls()
    ctrl.set_rate_limits(1.0, 0.5)
    level = (1.0, 0.0, 0.0, 0.0)
    # THEN the output sits on the limits with the right signs
    assert ctrl.update(level, 1.0, 0.0, 0.0, 0.0) == pytest.approx((1.0, 0.0, 0.0), abs=EXACT)
    assert ctrl.update(level, 0.0, -1.0, 0.0, 0.0) == pytest.approx((0.0, -1.0, 0.0), abs=EXACT)
    assert ctrl.update(level, 0.0, 0.0, -2.0, 0.0) == pytest.approx((0.0, 0.0, -0.5), abs=EXACT)
    # AND the yaw-rate feed-forward is limited too
    assert ctrl.update(level, 0.0, 0.0, NAN, 3.0) == pytest.approx((0.0, 0.0, 0.5), abs=EXACT)


@pytest.mark.parametrize("cls", CLASSES)
def test_no_heading_control_level_gives_yaw_rate_only(cls):
    # GIVEN level, setpoint level, yaw_sp NaN / WHEN yaw_rate_sp = 0.3 / THEN r = 0.3 only
    ctrl = cls()
    q = q_from_euler(0.0, 0.0, 1.2)
    assert ctrl.update(q, 0.0, 0.0, NAN, 0.3) == pytest.approx((0.0, 0.0, 0.3), abs=1e-12)


@pytest.mark.parametrize("cls", CLASSES)
def test_yaw_rate_feedforward_is_world_yaw_rate_when_tilted(cls):
    # GIVEN a vehicle held at roll 0.4, pitch -0.3 (setpoint = current) and no heading control
    ctrl = cls()
    roll, pitch, yaw = 0.4, -0.3, 0.7
    q = q_from_euler(roll, pitch, yaw)
    yaw_rate = 0.5
    # WHEN the rate setpoint is integrated for a short step
    rates = ctrl.update(q, roll, pitch, NAN, yaw_rate)
    h = 1e-6
    r2, p2, y2 = euler_from_q(_integrate(q, rates, h))
    # THEN the Euler yaw turns at yaw_rate while roll and pitch stay (exact kinematic conversion)
    assert wrap_pi(y2 - yaw) / h == pytest.approx(yaw_rate, abs=KINEMATIC_TOL * 1e3)
    assert (r2 - roll) / h == pytest.approx(0.0, abs=KINEMATIC_TOL * 1e3)
    assert (p2 - pitch) / h == pytest.approx(0.0, abs=KINEMATIC_TOL * 1e3)
    # AND the body rates are world-z expressed in the body frame, not (0, 0, yaw_rate)
    expected = (-math.sin(pitch) * yaw_rate, math.sin(roll) * math.cos(pitch) * yaw_rate,
                math.cos(roll) * math.cos(pitch) * yaw_rate)
    assert rates == pytest.approx(expected, abs=1e-9)


def test_euler_kinematic_conversion_tracks_euler_rates():
    # GIVEN the Euler controller at roll 0.3, pitch 0.2 with roll/pitch errors and a yaw rate
    ctrl = EulerAttitudeControl()
    ctrl.set_gains(2.0, 3.0, 0.0)
    roll, pitch, yaw = 0.3, 0.2, -1.0
    q = q_from_euler(roll, pitch, yaw)
    rates = ctrl.update(q, roll + 0.1, pitch - 0.05, NAN, 0.4)
    # WHEN integrated for a tiny step
    h = 1e-6
    r2, p2, y2 = euler_from_q(_integrate(q, rates, h))
    # THEN the Euler angles move at exactly the commanded Euler rates
    tol = 1e-5
    assert (r2 - roll) / h == pytest.approx(2.0 * 0.1, abs=tol)
    assert (p2 - pitch) / h == pytest.approx(3.0 * -0.05, abs=tol)
    assert wrap_pi(y2 - yaw) / h == pytest.approx(0.4, abs=tol)


@pytest.mark.parametrize("cls", CLASSES)
def test_no_heading_control_holds_tilt_while_turning(cls):
    # GIVEN a tilt setpoint, no heading control and a yaw rate command
    ctrl = cls()
    q = q_from_euler(0.0, 0.0, 0.0)
    # WHEN run for 3 s with the tilt setpoint roll 0.2, pitch -0.1 and yaw rate 0.4
    for _ in range(300):
        q = _integrate(q, ctrl.update(q, 0.2, -0.1, NAN, 0.4), DT)
    r, p, y = euler_from_q(q)
    # THEN the tilt is reached and the heading has advanced by about yaw_rate * t
    tilt_tol = 1e-3
    assert r == pytest.approx(0.2, abs=tilt_tol)
    assert p == pytest.approx(-0.1, abs=tilt_tol)
    assert y == pytest.approx(0.4 * 3.0, abs=0.02)


@pytest.mark.parametrize("cls", CLASSES)
def test_nan_attitude_commands_no_rotation(cls):
    # GIVEN a NaN attitude / WHEN updated / THEN zero rates, never NaN
    assert cls().update((NAN, 0.0, 0.0, 0.0), 0.1, 0.1, 0.1, 0.1) == (0.0, 0.0, 0.0)


# --------------------------------------------------------------------------- tilt in the setpoint's heading


def _body_z_world(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    return q_rotate(q_from_euler(roll, pitch, yaw), (0.0, 0.0, 1.0))


def test_tilt_in_heading_keeps_the_thrust_axis_in_the_world() -> None:
    """An Euler setpoint (r, p, yaw_sp) and the returned (r', p') at the current yaw give the same
    thrust axis: the tilt is flown in the world direction the setpoint means, mid-turn too."""
    from mavfc.lib.attitude_control import tilt_in_heading

    for yaw_sp, yaw in ((math.pi, 0.0), (0.3, -2.0), (1.0, 1.0)):
        for r, p in ((0.2, -0.1), (0.0, -0.4), (-0.3, 0.25)):
            r2, p2 = tilt_in_heading(r, p, yaw_sp - yaw)
            want = _body_z_world(r, p, yaw_sp)
            got = _body_z_world(r2, p2, yaw)
            assert got == pytest.approx(want, abs=1e-12)


def test_euler_law_tilts_towards_the_setpoint_frame_mid_turn() -> None:
    """Yaw 0, setpoint yaw 180 deg with pitch -0.2 (forward = south in that frame): the Euler law
    must pitch the vehicle *up* (nose up at yaw 0 = accelerate south), not down."""
    from mavfc.lib.attitude_control import EulerAttitudeControl

    c = EulerAttitudeControl()
    rates = c.update((1.0, 0.0, 0.0, 0.0), 0.0, -0.2, math.pi, 0.0)
    assert rates[1] > 0.0


@pytest.mark.parametrize("law", ["euler", "quat"])
def test_yaw_brake_caps_the_heading_rate_to_what_can_be_stopped(law: str) -> None:
    """With a yaw deceleration a, the rate asked towards a heading e away is at most sqrt(2 a e):
    a 180 deg step starts no faster than the vehicle can brake from; small errors are untouched."""
    from mavfc.lib.attitude_control import ATTITUDE_CONTROLLERS

    c = next(cls for cls in ATTITUDE_CONTROLLERS.values() if cls.NAME == law)()
    c.set_rate_limits(math.radians(220.0), math.radians(200.0))
    free = c.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 3.0, 0.0)[2]
    c.set_yaw_brake(0.5)
    braked = c.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 3.0, 0.0)[2]
    assert free > 1.7 and braked == pytest.approx(math.sqrt(2.0 * 0.5 * 3.0), rel=1e-3)
    small = c.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.05, 0.0)[2]
    c.set_yaw_brake(0.0)
    assert small == pytest.approx(c.update((1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.05, 0.0)[2])


def _fresh(x: float) -> float:
    """An equal float, a new object with the same bits (-0.0 stays -0.0)."""
    return struct.unpack("d", struct.pack("d", x))[0]


def test_quaternion_reused_tilt_setpoint_is_exactly_a_fresh_one():
    # GIVEN two quaternion laws and a moving attitude; one gets the very same setpoint floats for
    # several steps (the setpoint comes at 100 Hz, the attitude at the gyro rate), the other equal
    # new floats each step with its kept tilt forgotten (white box: it always computes afresh); the
    # setpoint changes, also between 0.0 and -0.0 (same value, other bits)
    a, b = QuaternionAttitudeControl(), QuaternionAttitudeControl()
    setpoints = [(0.1, -0.05), (0.0, -0.0), (-0.0, 0.0), (0.3, 0.2), (NAN, 0.1)]
    q = q_from_euler(0.05, 0.02, 0.4)
    for k in range(100):
        roll_sp, pitch_sp = setpoints[(k // 4) % len(setpoints)]
        yaw_sp = NAN if k % 3 else 0.5
        ra = a.update(q, roll_sp, pitch_sp, yaw_sp, 0.1)
        b._c_roll = None
        rb = b.update(q, _fresh(roll_sp), _fresh(pitch_sp), yaw_sp, 0.1)
        # THEN the outputs are bit-identical at every step
        assert [struct.pack("d", v) for v in ra] == [struct.pack("d", v) for v in rb]
        q = _integrate(q, ra, DT)
