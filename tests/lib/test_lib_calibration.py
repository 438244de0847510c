"""Calibration maths: the correction model and each calibration on synthetic data with known errors."""

import math
import random

import pytest

from mavfc.lib.board_rotation import body_to_sensor, rotation_matrix
from mavfc.lib.calibration import (
    IDENTITY,
    SIDES,
    CalibrationError,
    Correction,
    accel_six_position,
    board_matrix,
    detect_side,
    ellipsoid_fit,
    euler_matrix,
    gyro_offsets,
    level_offsets,
    matrix_euler,
)


def test_identity_correction_is_flagged_and_exact():
    c = Correction()
    assert c.identity and c.apply((1.0, -2.0, 3.0)) == (1.0, -2.0, 3.0)
    assert board_matrix(0) == IDENTITY and Correction(board_matrix(0)).identity
    assert not Correction(board_matrix(2)).identity and not Correction(offset=(0.1, 0, 0)).identity


def test_apply_then_invert_round_trips_with_rotation_offset_scale_and_level():
    c = Correction(board_matrix(10, (1.5, -2.0, 0.5)), (0.1, -0.2, 0.3), (1.02, 0.97, 1.01))
    v = (0.3, -9.7, 1.2)
    assert c.invert(c.apply(v)) == pytest.approx(v, abs=1e-12)
    # PX4's order: offset and scale on chip axes first, then the mounting
    m = rotation_matrix(10)
    raw = (1.0, 2.0, 3.0)
    want = tuple(sum(m[i][j] * (raw[j] - (0.1, -0.2, 0.3)[j]) * (1.02, 0.97, 1.01)[j] for j in range(3))
                 for i in range(3))
    assert Correction(m, (0.1, -0.2, 0.3), (1.02, 0.97, 1.01)).apply(raw) == pytest.approx(want)


def test_euler_round_trip():
    for rpy in ((0.1, -0.2, 0.3), (-1.0, 0.5, 2.5)):
        assert matrix_euler(euler_matrix(*rpy)) == pytest.approx(rpy)


def test_gyro_offsets_mean_and_motion_refused():
    rng = random.Random(1)
    bias = (0.011, -0.02, 0.004)
    still = [tuple(b + rng.gauss(0, 0.003) for b in bias) for _ in range(400)]
    assert gyro_offsets(still) == pytest.approx(bias, abs=5e-4)
    moving = [(0.5 * math.sin(k / 10), 0.0, 0.0) for k in range(400)]
    with pytest.raises(CalibrationError, match="motion"):
        gyro_offsets(moving)


def test_detect_side_names_px4_sides():
    assert detect_side((0.1, 0.2, -9.7)) == "down"
    assert detect_side((0.0, 0.0, 9.8)) == "up"
    assert detect_side((9.8, 0.3, 0.1)) == "back"  # tail down: +x up
    assert detect_side((0.0, 9.8, 0.0)) == "left"
    assert detect_side((6.9, 0.0, -6.9)) is None  # 45 degrees: no side


@pytest.mark.parametrize("rotation", [0, 2, 12])
def test_six_position_recovers_offset_and_scale_in_the_chip_frame(rotation):
    rng = random.Random(rotation)
    offset, gain = (0.35, -0.22, 0.18), (1.03, 0.98, 1.015)  # chip reading = gain * true + offset
    c = Correction(rotation_matrix(rotation))
    means, truth = {}, {}
    for side, g_body in SIDES.items():
        # held roughly on the side (a couple of degrees off) and averaged
        tilt = euler_matrix(math.radians(rng.uniform(-2, 2)), math.radians(rng.uniform(-2, 2)), 0.0)
        g_tilted = tuple(sum(tilt[i][j] * g_body[j] for j in range(3)) for i in range(3))
        chip_true = body_to_sensor(rotation, g_tilted)
        means[side] = tuple(gn * t + o for gn, t, o in zip(gain, chip_true, offset))
        truth[side] = c.invert_rotation(g_body)
    off, scale = accel_six_position(means, truth)
    assert off == pytest.approx(offset, abs=0.02)
    assert [s * g for s, g in zip(scale, gain)] == pytest.approx([1, 1, 1], abs=2e-3)


def test_six_position_needs_all_sides():
    with pytest.raises(CalibrationError, match="six sides"):
        accel_six_position({"down": (0, 0, -9.8)}, {"down": (0, 0, -9.8)})


def test_level_offsets_recover_a_tilted_board_and_compose():
    roll, pitch = math.radians(2.0), math.radians(-3.0)
    f = tuple(v * 9.80665 for v in (math.sin(pitch), -math.sin(roll) * math.cos(pitch),
                                     -math.cos(roll) * math.cos(pitch)))
    x, y, z = level_offsets(f, (0.0, 0.0, 0.0))
    assert (x, y, z) == pytest.approx((2.0, -3.0, 0.0), abs=1e-9)
    # after applying that trim the board reads level; a second calibration keeps it
    c = Correction(board_matrix(0, (x, y, z)))
    assert level_offsets(c.apply(f), (x, y, z)) == pytest.approx((x, y, z), abs=1e-9)
    with pytest.raises(CalibrationError, match="not level"):
        level_offsets((5.0, 0.0, -8.0), (0.0, 0.0, 0.0))


def test_ellipsoid_fit_recovers_hard_and_soft_iron():
    rng = random.Random(3)
    centre, gain = (0.12, -0.31, 0.05), (1.10, 0.93, 1.02)
    pts = []
    for _ in range(400):
        u = [rng.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(v * v for v in u))
        pts.append(tuple(0.48 * gn * v / n + c + rng.gauss(0, 0.002) for v, gn, c in zip(u, gain, centre)))
    off, scale = ellipsoid_fit(pts)
    assert off == pytest.approx(centre, abs=3e-3)
    products = [s * g for s, g in zip(scale, gain)]
    assert max(products) / min(products) == pytest.approx(1.0, abs=0.01)  # soft iron up to a common factor
    with pytest.raises(CalibrationError):
        ellipsoid_fit(pts[:5])


def test_solve_linear_against_a_known_system():
    from mavfc.lib.calibration import solve_linear

    a = [[4.0, 1.0, 2.0], [1.0, 5.0, -1.0], [2.0, -1.0, 6.0]]
    x = [1.5, -2.0, 0.25]
    b = [sum(a[i][j] * x[j] for j in range(3)) for i in range(3)]
    assert solve_linear(a, b) == pytest.approx(x)
    with pytest.raises(CalibrationError, match="singular"):
        solve_linear([[1.0, 2.0], [2.0, 4.0]], [1.0, 2.0])
