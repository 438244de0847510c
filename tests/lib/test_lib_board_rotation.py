import math

import pytest

from mavfc.lib.board_rotation import ROTATIONS_DEG, body_to_sensor, rotation_matrix, sensor_to_body


def test_identity_and_yaw_90():
    assert sensor_to_body(0, (1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    # Sensor x along body y (rotated 90 deg clockwise seen from above, FRD): x_s -> y_b.
    assert sensor_to_body(2, (1.0, 0.0, 0.0)) == (0.0, 1.0, 0.0)
    assert sensor_to_body(8, (0.0, 1.0, 1.0)) == (0.0, -1.0, -1.0)  # roll 180: upside down


@pytest.mark.parametrize("rot", sorted(ROTATIONS_DEG))
def test_every_rotation_is_orthonormal_and_inverts(rot):
    m = rotation_matrix(rot)
    for i in range(3):
        for j in range(3):
            dot = sum(m[i][k] * m[j][k] for k in range(3))
            assert math.isclose(dot, 1.0 if i == j else 0.0, abs_tol=1e-9)
    v = (0.3, -1.2, 9.7)
    back = sensor_to_body(rot, body_to_sensor(rot, v))
    assert all(math.isclose(a, b, abs_tol=1e-9) for a, b in zip(back, v))


def test_unknown_rotation_is_refused():
    with pytest.raises(ValueError, match="board rotation 99"):
        rotation_matrix(99)
