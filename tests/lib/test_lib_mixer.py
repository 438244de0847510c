"""Unit tests for mavfc.lib.mixer (X quad, FRD, attitude-priority desaturation)."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.mixer import EFFECTIVENESS, MIX_MATRIX, ROTOR_POSITIONS_FRD, ROTOR_SPIN, Mixer

EXACT = 1e-12
IDLE = 0.05
YAW_MOMENT_PER_THRUST = 0.016  # rotor drag torque / thrust (m), the reference airframe's constant


def _body_torque(motors) -> tuple[float, float, float]:
    """Physical torque on the frame from per-rotor thrusts, from the published geometry:
    tau = sum r_i x (0, 0, -T_i) - spin_i * k * T_i * z (CW rotor: reaction -z)."""
    tx = ty = tz = 0.0
    for (x, y, _), spin, t in zip(ROTOR_POSITIONS_FRD, ROTOR_SPIN, motors):
        tx += -y * t
        ty += x * t
        tz += -spin * YAW_MOMENT_PER_THRUST * t
    return tx, ty, tz


def test_zero_torque_zero_thrust_gives_idle_and_bottom_flag():
    # GIVEN an armed mixer / WHEN all-zero command
    motors, flags, thrust_flag = Mixer(IDLE).mix((0.0, 0.0, 0.0), 0.0)
    # THEN every motor at idle, no axis flags, thrust flagged bottom (0 requested, idle delivered)
    assert motors == (IDLE, IDLE, IDLE, IDLE)
    assert flags == (0, 0, 0)
    assert thrust_flag == -1


def test_zero_idle_zero_command_gives_zero_and_no_flags():
    # GIVEN idle 0 / WHEN zero command / THEN zero motors, no flags at all
    assert Mixer(0.0).mix((0.0, 0.0, 0.0), 0.0) == ((0.0, 0.0, 0.0, 0.0), (0, 0, 0), 0)


def test_disarmed_gives_all_zeros():
    # GIVEN a disarmed mixer / WHEN any command / THEN all motors 0 and no flags
    assert Mixer(IDLE).mix((0.5, -0.5, 0.5), 0.7, armed=False) == ((0.0, 0.0, 0.0, 0.0), (0, 0, 0), 0)


def test_pure_thrust_equal_on_all_motors():
    motors, flags, tf = Mixer(IDLE).mix((0.0, 0.0, 0.0), 0.6)
    assert motors == pytest.approx((0.6, 0.6, 0.6, 0.6), abs=EXACT)
    assert flags == (0, 0, 0)
    assert tf == 0


def test_documented_mixing_formula():
    # GIVEN a small command that fits / WHEN mixed / THEN the docstring's formula, term by term
    r, p, y, t = 0.05, 0.03, 0.02, 0.5
    motors, flags, tf = Mixer(IDLE).mix((r, p, y), t)
    assert motors == pytest.approx((t + r + p - y, t - r + p + y, t - r - p - y, t + r - p + y), abs=EXACT)
    assert flags == (0, 0, 0)
    assert tf == 0
    # AND MIX_MATRIX encodes the same formula, EFFECTIVENESS its transpose
    for i in range(4):
        assert motors[i] == pytest.approx(sum(c * v for c, v in zip(MIX_MATRIX[i], (r, p, y, t))), abs=EXACT)
        for j in range(4):
            assert EFFECTIVENESS[j][i] == MIX_MATRIX[i][j]


@pytest.mark.parametrize(
    ("torque", "axis"),
    [((0.1, 0.0, 0.0), 0), ((-0.1, 0.0, 0.0), 0), ((0.0, 0.1, 0.0), 1), ((0.0, -0.1, 0.0), 1),
     ((0.0, 0.0, 0.1), 2), ((0.0, 0.0, -0.1), 2)],
)
def test_command_produces_physical_torque_of_the_same_sign(torque, axis):
    # GIVEN hover thrust and a command on one axis
    motors, _, _ = Mixer(IDLE).mix(torque, 0.5)
    # WHEN the rotor thrusts act on the published geometry (positions, spin directions)
    tau = _body_torque(motors)
    # THEN the body torque is along the commanded axis with the commanded sign, nothing else
    for i in range(3):
        if i == axis:
            assert math.copysign(1.0, tau[i]) == math.copysign(1.0, torque[axis])
            assert abs(tau[i]) > 1e-4
        else:
            assert tau[i] == pytest.approx(0.0, abs=EXACT)


def test_named_signs_roll_right_needs_left_motors_pitch_up_needs_front_yaw_right_needs_ccw():
    m = Mixer(IDLE)
    fl, fr, br, bl = m.mix((0.1, 0.0, 0.0), 0.5)[0]
    assert fl > fr and bl > br  # roll right: left motors up
    fl, fr, br, bl = m.mix((0.0, 0.1, 0.0), 0.5)[0]
    assert fl > bl and fr > br  # nose up: front motors up
    fl, fr, br, bl = m.mix((0.0, 0.0, 0.1), 0.5)[0]
    assert fr > fl and bl > br  # nose right: CCW motors (FR, BL) up
    assert ROTOR_SPIN == (1, -1, 1, -1)  # FL, BR clockwise seen from above


def test_rotor_positions_are_the_papers_order():
    # GIVEN the constants / THEN FL, FR, BR, BL in FRD, unit length
    signs = [(math.copysign(1, x), math.copysign(1, y)) for x, y, _ in ROTOR_POSITIONS_FRD]
    assert signs == [(1, -1), (1, 1), (-1, 1), (-1, -1)]
    for x, y, z in ROTOR_POSITIONS_FRD:
        assert math.hypot(x, y, z) == pytest.approx(1.0, abs=EXACT)


def test_thrust_above_one_clamps_and_flags_top():
    motors, flags, tf = Mixer(IDLE).mix((0.0, 0.0, 0.0), 1.4)
    assert motors == (1.0, 1.0, 1.0, 1.0)
    assert flags == (0, 0, 0)
    assert tf == 1


def test_high_thrust_roll_shifts_collective_down_and_keeps_roll():
    # GIVEN full thrust and a roll command of 0.2 (fits in the range, not at that thrust)
    motors, flags, tf = Mixer(IDLE).mix((0.2, 0.0, 0.0), 1.0)
    fl, fr, br, bl = motors
    # THEN the roll differential is fully delivered, the collective moved down, top flagged
    assert (fl - fr) == pytest.approx(0.4, abs=EXACT)
    assert (bl - br) == pytest.approx(0.4, abs=EXACT)
    assert max(motors) == pytest.approx(1.0, abs=EXACT)
    assert flags == (0, 0, 0)
    assert tf == 1


def test_low_thrust_pitch_shifts_collective_up_and_keeps_pitch():
    # GIVEN near-zero thrust and a nose-down command (air mode: keep authority at low throttle)
    motors, flags, tf = Mixer(IDLE).mix((0.0, -0.15, 0.0), 0.0)
    fl, fr, br, bl = motors
    # THEN the pitch differential is delivered around a raised collective, bottom flagged
    assert (bl - fl) == pytest.approx(0.3, abs=EXACT)
    assert min(motors) == pytest.approx(IDLE, abs=EXACT)
    assert flags == (0, 0, 0)
    assert tf == -1


def test_roll_pitch_too_big_scaled_together_direction_kept_and_flagged():
    # GIVEN roll 0.8, pitch -0.4: differential span 2.4 > 0.95 available
    motors, flags, tf = Mixer(IDLE).mix((0.8, -0.4, 0.0), 0.5)
    fl, fr, br, bl = motors
    # THEN both scaled by the same factor (ratio kept), the range is fully used, both flagged
    roll_delivered = (fl + bl - fr - br) / 4.0
    pitch_delivered = (fl + fr - bl - br) / 4.0
    assert roll_delivered / pitch_delivered == pytest.approx(-2.0, abs=1e-9)
    assert max(motors) == pytest.approx(1.0, abs=EXACT)
    assert min(motors) == pytest.approx(IDLE, abs=EXACT)
    assert flags == (1, -1, 0)
    # AND the collective is centred at (1 + idle) / 2 = 0.525: moved up from 0.5 -> bottom flag
    assert sum(motors) / 4.0 == pytest.approx((1.0 + IDLE) / 2.0, abs=EXACT)
    assert tf == -1


def test_yaw_is_reduced_first_and_never_costs_roll_pitch_or_thrust():
    # GIVEN a roll command that uses most of the range and a big yaw command
    m = Mixer(IDLE)
    motors, flags, tf = m.mix((0.3, 0.0, 0.5), 0.5)
    fl, fr, br, bl = motors
    # THEN roll is fully delivered, the collective is untouched, yaw is cut and flagged +
    assert (fl + bl - fr - br) / 4.0 == pytest.approx(0.3, abs=EXACT)
    assert sum(motors) / 4.0 == pytest.approx(0.5, abs=EXACT)
    yaw_delivered = (fr + bl - fl - br) / 4.0
    assert 0.0 < yaw_delivered < 0.5
    assert flags == (0, 0, 1)
    assert tf == 0
    # AND the yaw got exactly the head-room: one motor touches a limit
    assert max(motors) == pytest.approx(1.0, abs=EXACT) or min(motors) == pytest.approx(IDLE, abs=EXACT)


def test_negative_yaw_saturation_flag_negative():
    motors, flags, tf = Mixer(IDLE).mix((0.0, 0.0, -0.9), 0.5)
    assert flags == (0, 0, -1)
    fl, fr, br, bl = motors
    assert (fr + bl - fl - br) / 4.0 == pytest.approx(-0.45, abs=EXACT)  # all the head-room
    assert tf == 0


@pytest.mark.parametrize("thrust", [0.0, 0.3, 0.6, 1.0])
@pytest.mark.parametrize("torque", [(1.0, 1.0, 1.0), (-1.0, 0.5, -1.0), (0.2, -0.9, 0.7), (0.0, 0.0, 1.0)])
def test_outputs_always_within_idle_and_one(torque, thrust):
    motors, _, _ = Mixer(IDLE).mix(torque, thrust)
    assert all(IDLE - EXACT <= m <= 1.0 + EXACT for m in motors)


def test_nan_inputs_never_reach_motors():
    # GIVEN NaN torque and thrust / WHEN mixed / THEN finite motors (NaN counts as 0)
    motors, flags, _ = Mixer(IDLE).mix((math.nan, 0.1, math.inf), math.nan)
    assert all(math.isfinite(m) for m in motors)
    assert all(IDLE <= m <= 1.0 for m in motors)
    assert flags[0] == 0 and flags[2] == 0


def test_invalid_idle_rejected():
    with pytest.raises(ValueError):
        Mixer(1.0)
    with pytest.raises(ValueError):
        Mixer(-0.1)
