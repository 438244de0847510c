import math
import random

from mavfc import frames as F

TOL = 1e-9


def test_euler_round_trip():
    rng = random.Random(1)
    for _ in range(200):
        r, p, y = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        r2, p2, y2 = F.euler_from_q(F.q_from_euler(r, p, y))
        assert abs(F.wrap_pi(r - r2)) < 1e-7 and abs(p - p2) < 1e-7 and abs(F.wrap_pi(y - y2)) < 1e-7


def test_rotation_conventions_frd_ned():
    # GIVEN a 90 deg yaw (nose east) WHEN rotating body forward to world THEN it points east
    q = F.q_from_euler(0.0, 0.0, math.pi / 2)
    x, y, z = F.q_rotate(q, (1.0, 0.0, 0.0))
    assert abs(x) < TOL and abs(y - 1.0) < TOL and abs(z) < TOL
    # positive roll = right side down: body +y (right wing) points down (+z NED)
    q = F.q_from_euler(math.pi / 2, 0.0, 0.0)
    assert abs(F.q_rotate(q, (0.0, 1.0, 0.0))[2] - 1.0) < TOL
    # positive pitch = nose up: body +x points up (-z NED)
    q = F.q_from_euler(0.0, math.pi / 2 * 0.999, 0.0)
    assert F.q_rotate(q, (1.0, 0.0, 0.0))[2] < -0.99
    v = (0.3, -0.2, 0.9)
    back = F.q_rotate_inv(q, F.q_rotate(q, v))
    assert all(abs(a - b) < TOL for a, b in zip(back, v))


def test_global_local_round_trip():
    ref = (47.397742, 8.545594, 488.0)
    for ned in [(0.0, 0.0, 0.0), (100.0, -50.0, -20.0), (-3000.0, 2500.0, 5.0)]:
        lat, lon, alt = F.local_ned_to_global(ned, *ref)
        back = F.global_to_local_ned(lat, lon, alt, *ref)
        assert all(abs(a - b) < 1e-3 for a, b in zip(back, ned))
    lat, lon, _ = F.local_ned_to_global((111.2, 0.0, 0.0), *ref)
    assert abs(lat - ref[0] - 0.001) < 2e-5  # ~111 m per millidegree of latitude


def test_enu_ned_and_flu_frd_are_involutions():
    v = (1.0, 2.0, 3.0)
    assert F.enu_to_ned(F.ned_to_enu(v)) == v
    assert F.flu_to_frd(F.frd_to_flu(v)) == v
