"""PX4's attitude failure detector (mavfc.lib.failure_detector): thresholds, the trigger time, the
modes it watches, and bad input."""

from __future__ import annotations

import math

from mavfc.lib.failure_detector import AttitudeFailureDetector, roll_pitch

DT = 20_000  # the commander's 50 Hz


def _q(roll_deg: float, pitch_deg: float, yaw_deg: float = 0.0) -> tuple[float, float, float, float]:
    r, p, y = (math.radians(a) * 0.5 for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _hold(fd: AttitudeFailureDetector, q, seconds: float, t0: int = 0, controlled: bool = True):  # type: ignore[no-untyped-def]
    """Feed ``q`` for ``seconds`` at 50 Hz; the time after the last sample and the first time a flag rose."""
    first = None
    t = t0
    for _ in range(int(round(seconds * 1e6 / DT))):
        r, p = fd.update(t, q, controlled)
        if (r or p) and first is None:
            first = t
        t += DT
    return t, first


def test_roll_pitch_are_px4_euler_angles() -> None:
    for roll, pitch in ((10.0, -20.0), (-75.0, 5.0), (170.0, 0.0), (0.0, 80.0)):
        r, p = roll_pitch(_q(roll, pitch, 33.0))
        assert math.isclose(math.degrees(r), roll, abs_tol=1e-9)
        assert math.isclose(math.degrees(p), pitch, abs_tol=1e-9)


def test_a_tilt_within_the_limit_never_fails() -> None:
    fd = AttitudeFailureDetector()
    _, first = _hold(fd, _q(59.0, -59.0), 10.0)
    assert first is None


def test_beyond_the_limit_fails_after_the_trigger_time_and_clears_at_once() -> None:
    fd = AttitudeFailureDetector()
    t, first = _hold(fd, _q(120.0, 0.0), 1.0)
    assert first == 300_000  # FD_FAIL_R_TTRI 0.3 s after the first sample beyond 60 deg
    assert fd.roll_failed and not fd.pitch_failed
    fd.update(t, _q(10.0, 0.0), True)
    assert not fd.roll_failed  # no hysteresis on the way out
    fd = AttitudeFailureDetector()
    _, first = _hold(fd, _q(0.0, -70.0), 1.0)
    assert first == 300_000 and fd.pitch_failed and not fd.roll_failed


def test_a_short_excursion_does_not_fail() -> None:
    fd = AttitudeFailureDetector()
    t, _ = _hold(fd, _q(90.0, 0.0), 0.28)  # 14 samples: 0.26 s since the first
    t, _ = _hold(fd, _q(0.0, 0.0), 0.1, t)
    t, first = _hold(fd, _q(90.0, 0.0), 0.28, t)
    assert first is None  # the timer restarted: each excursion was shorter than 0.3 s


def test_upside_down_fails_both_ways_round() -> None:
    fd = AttitudeFailureDetector()
    _, first = _hold(fd, (0.0, 1.0, 0.0, 0.0), 0.5)  # roll 180 deg
    assert first is not None and fd.roll_failed


def test_configuration_zero_disables_an_axis_and_the_times_apply() -> None:
    fd = AttitudeFailureDetector()
    fd.configure(0.0, 45.0, 0.3, 1.0)
    _, first = _hold(fd, _q(150.0, 0.0), 2.0)
    assert first is None  # roll check off
    fd = AttitudeFailureDetector()
    fd.configure(0.0, 45.0, 0.3, 1.0)
    _, first = _hold(fd, _q(0.0, 50.0), 2.0)
    assert first == 1_000_000


def test_only_while_a_mode_controls_the_attitude() -> None:
    fd = AttitudeFailureDetector()
    t, first = _hold(fd, _q(170.0, 0.0), 2.0, controlled=False)  # ACRO: a flip is the pilot's
    assert first is None
    t, first = _hold(fd, _q(170.0, 0.0), 0.4, t, controlled=True)
    assert first is not None  # the trigger time counts from when the attitude is controlled
    fd.update(t, _q(170.0, 0.0), False)
    assert not fd.roll_failed


def test_no_or_bad_attitude_clears_and_never_raises() -> None:
    fd = AttitudeFailureDetector()
    t, _ = _hold(fd, _q(170.0, 0.0), 1.0)
    assert fd.roll_failed
    assert fd.update(t, None, True) == (False, False)
    assert fd.update(t + DT, (math.nan, 0.0, 0.0, 1.0), True) == (False, False)
    assert fd.update(t + 2 * DT, (2.0, 0.0, 0.0, 0.0), True) == (False, False)  # not unit: still no raise
