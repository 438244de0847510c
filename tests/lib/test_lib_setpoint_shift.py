"""The reset offset of the autonomous modes' setpoint: it starts at the estimator's jump and
returns to zero on a leg's jerk-limited S-curve (its speed, acceleration and jerk limits), ends at
rest exactly at zero, and a second jump re-plans from where the first one's offset was."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.setpoint_shift import SetpointShift

DT = 0.01
LIMITS = (2.0, 1.0, 3.0, 4.0)  # horizontal and vertical speed, acceleration, jerk


def _run(shift: SetpointShift, seconds: float) -> list:
    rows = []
    for _ in range(int(seconds / DT)):
        shift.step(DT)
        rows.append((shift.offset, shift.velocity))
    return rows


def test_nothing_until_a_reset() -> None:
    s = SetpointShift()
    assert not s.active
    s.step(DT)
    assert s.offset == (0.0, 0.0, 0.0) and s.velocity == (0.0, 0.0, 0.0)
    s.add((math.nan, 0.0, 0.0), *LIMITS)  # a non-finite part is no jump
    assert not s.active


def test_offset_returns_to_zero_within_its_limits() -> None:
    s = SetpointShift()
    s.add((3.0, -4.0, -0.5), *LIMITS)  # 5 m horizontally
    assert s.offset == (3.0, -4.0, -0.5)
    rows = _run(s, 8.0)
    assert not s.active and rows[-1] == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    speeds = [math.hypot(v[0], v[1]) for _, v in rows]
    assert max(speeds) == pytest.approx(2.0) and max(abs(v[2]) for _, v in rows) <= 1.0 + 1e-12
    acc = [(b - a) / DT for a, b in zip(speeds, speeds[1:])]
    assert max(abs(a) for a in acc) <= 3.0 + 1e-6
    assert max(abs(b - a) for a, b in zip(acc, acc[1:])) <= 4.0 * DT + 1e-6  # the acceleration ramps
    for (o, v), (o1, _) in zip(rows, rows[1:]):
        assert o1[0] * o[0] >= 0.0 and o1[1] * o[1] >= 0.0  # straight back, never past zero
        assert abs(o[1] * 3.0 + o[0] * 4.0) < 1e-9  # along the jump's own direction
        assert v[0] * o[0] <= 0.0  # the feed-forward points towards zero


def test_the_velocity_is_the_offsets_rate() -> None:
    s = SetpointShift()
    s.add((0.0, 2.0, 0.0), *LIMITS)
    rows = _run(s, 2.0)
    for (o0, v0), (o1, v1) in zip(rows[10:60], rows[11:61]):
        assert (o1[1] - o0[1]) / DT == pytest.approx(0.5 * (v0[1] + v1[1]), abs=1e-3)


def test_a_second_jump_replans_from_the_moving_offset() -> None:
    s = SetpointShift()
    s.add((2.0, 0.0, 0.0), *LIMITS)
    rows = _run(s, 1.0)
    o, v = rows[-1]
    s.add((1.0, 0.0, 0.0), *LIMITS)
    assert s.offset == pytest.approx((o[0] + 1.0, 0.0, 0.0))
    s.step(DT)
    assert s.velocity[0] == pytest.approx(v[0], abs=0.05)  # still shrinking at the speed it had
    _run(s, 6.0)
    assert not s.active


def test_clear() -> None:
    s = SetpointShift()
    s.add((1.0, 0.0, 0.0), *LIMITS)
    s.step(DT)
    s.clear()
    assert not s.active and s.velocity == (0.0, 0.0, 0.0)
