"""PX4's attitude failure detector (``FailureDetector::updateAttitudeStatus``), pure maths.

Why: a vehicle that flips over (a motor or propeller lost, a collision, a wrong mixer) must stop
its motors rather than keep fighting on the ground. PX4 declares a *roll* or *pitch* failure
when the Euler angle stays beyond ``FD_FAIL_R`` / ``FD_FAIL_P`` (60 deg by default, 0 = off)
for ``FD_FAIL_R_TTRI`` / ``FD_FAIL_P_TTRI`` (0.3 s), and only while a mode controls the attitude
(in ACRO or manual the pilot may flip on purpose). The flag clears as soon as the angle is back
within the limit (PX4's hysteresis is on the way in only). The commander decides what follows
(:mod:`mavfc.modules.commander_failure_detector`).

Roll and pitch are PX4's Euler angles (ZYX): an upside-down vehicle reads roll 180 deg, a
vehicle on its nose pitch 90 deg.
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]


def roll_pitch(q: Quat) -> tuple[float, float]:
    """Euler roll and pitch (rad) of a (w, x, y, z) body-to-NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    return roll, pitch


class _Hysteresis:
    """True once the input has been true for ``delay_us`` without a break; false at once."""

    __slots__ = ("delay_us", "_since_us", "state")

    def __init__(self) -> None:
        self.delay_us = 0
        self._since_us = -1
        self.state = False

    def update(self, t_us: int, value: bool) -> bool:
        if not value:
            self._since_us = -1
            self.state = False
        else:
            if self._since_us < 0:
                self._since_us = t_us
            if t_us - self._since_us >= self.delay_us:
                self.state = True
        return self.state


class AttitudeFailureDetector:
    """Roll / pitch failure flags from the attitude estimate; see the module docstring."""

    def __init__(self) -> None:
        self._max_roll = self._max_pitch = math.radians(60.0)
        self._roll = _Hysteresis()
        self._pitch = _Hysteresis()
        self.configure(60.0, 60.0, 0.3, 0.3)

    def configure(self, max_roll_deg: float, max_pitch_deg: float, roll_ttri_s: float, pitch_ttri_s: float) -> None:
        """The FD_FAIL_* parameters (angles in degrees, 0 disables that axis; times in seconds)."""
        self._max_roll = math.radians(max(0.0, float(max_roll_deg)))
        self._max_pitch = math.radians(max(0.0, float(max_pitch_deg)))
        self._roll.delay_us = int(round(max(0.0, float(roll_ttri_s)) * 1e6))
        self._pitch.delay_us = int(round(max(0.0, float(pitch_ttri_s)) * 1e6))

    @property
    def roll_failed(self) -> bool:
        return self._roll.state

    @property
    def pitch_failed(self) -> bool:
        return self._pitch.state

    def update(self, t_us: int, q: Quat | None, attitude_controlled: bool) -> tuple[bool, bool]:
        """One check at ``t_us`` (microseconds). ``q`` None or not finite, or no mode controlling
        the attitude: both flags clear (PX4 resets them outside attitude-controlled modes)."""
        if q is None or not attitude_controlled or not all(math.isfinite(c) for c in q):
            return self._roll.update(t_us, False), self._pitch.update(t_us, False)
        roll, pitch = roll_pitch(q)
        r = self._roll.update(t_us, self._max_roll > 0.0 and abs(roll) > self._max_roll)
        p = self._pitch.update(t_us, self._max_pitch > 0.0 and abs(pitch) > self._max_pitch)
        return r, p
