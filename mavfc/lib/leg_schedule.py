"""Where the carrot is along one leg of a line trajectory, against time: pure maths, no bus or clock.

Why a file of its own: :mod:`mavfc.lib.trajectory` decides *which* leg is flown (waypoints,
acceptance, holds, the paper's line points); this decides *how fast* the carrot goes along it
(PX4's ``MPC_ACC_HOR`` and ``MPC_JERK_AUTO``, :mod:`mavfc.lib.jerk_profile`), which is the part
that grows with PX4's behaviour (a speed change in the middle of a leg, a waypoint flown through).

A leg starts at speed ``v0`` (0, or the speed a waypoint was flown through at) and ends at rest or
at ``v_end``. It is scheduled as a jerk-limited S-curve, or as a trapezoid (``jerk`` 0, the profile
before the jerk limit), or at constant speed (``accel`` 0). A cruise speed that changes during the
leg re-plans the rest of it from where the carrot is and how fast it goes.
"""

from __future__ import annotations

import math

from mavfc.lib.jerk_profile import JerkProfile, plan, trapezoid_at

__all__ = ["LegSchedule"]

# The jerk a re-planned trapezoid leg uses (MPC_JERK_AUTO 0): steps of acceleration in microseconds.
_STEP_JERK = 1.0e6


class LegSchedule:
    """The carrot's (distance along the leg, speed, acceleration) at a time on the caller's clock."""

    __slots__ = ("length", "t0", "v_end", "_accel", "_jerk", "_jp", "_jp_t0", "_jp_s0", "_jp_v")

    def __init__(self) -> None:
        self.length = 0.0
        self.t0 = 0.0  # the leg's clock starts here (s, the caller's clock)
        self.v_end = 0.0
        self._accel = 0.0
        self._jerk = 0.0
        # The leg's profile (None = the trapezoid of cruise _jp_v), planned at the start or again
        # from a speed change: it starts _jp_t0 s into the leg, _jp_s0 m along it, for cruise _jp_v.
        self._jp: JerkProfile | None = None
        self._jp_t0 = 0.0
        self._jp_s0 = 0.0
        self._jp_v = 0.0

    def start(self, length: float, t0: float, cruise: float, accel: float, jerk: float, v0: float = 0.0,
              v_end: float = 0.0) -> None:
        """A new leg of ``length`` m from time ``t0``; ``v0`` and ``v_end`` > 0 need ``accel`` > 0."""
        self.length = length
        self.t0 = t0
        self.v_end = v_end
        self._accel = accel
        self._jerk = jerk
        self._jp = None
        self._jp_t0, self._jp_s0, self._jp_v = 0.0, 0.0, cruise
        if accel > 0.0 and cruise > 0.0 and length > 0.0 and (jerk > 0.0 or v0 > 0.0 or v_end > 0.0):
            self._jp = plan(length, v0, cruise, accel, jerk if jerk > 0.0 else _STEP_JERK, v_end)

    @property
    def arrival_s(self) -> float:
        """When the carrot is at the end (on the caller's clock); inf for a trapezoid or constant
        speed, whose end is not needed (the leg waits there for the vehicle)."""
        jp = self._jp
        return self.t0 + self._jp_t0 + jp.duration if jp is not None else math.inf

    @property
    def end_speed(self) -> float:
        """The carrot's speed at the end (``v_end``, cut to the cruise speed of the last re-plan)."""
        jp = self._jp
        return jp.end_speed if jp is not None else 0.0

    def at(self, t_s: float, cruise: float) -> tuple[float, float, float]:
        """(distance along the leg m, speed m/s, acceleration m/s²) of the carrot at ``t_s``, for
        the cruise speed now. A cruise speed changed since the plan re-plans the rest of the leg
        from where the carrot is and how fast it goes (a trapezoid's would otherwise jump back along
        the leg, and the vehicle wait for it)."""
        t = t_s - self.t0
        if cruise != self._jp_v and cruise > 0.0:
            s0, sv, _ = self._planned(t)
            rest = max(0.0, self.length - s0)
            a = self._accel
            if a > 0.0:
                jp = plan(rest, sv, cruise, a, self._jerk if self._jerk > 0.0 else _STEP_JERK, self.v_end)
            else:  # constant speed: the new one from here
                jp = JerkProfile([(rest / cruise, 0.0)], cruise)
            self._jp, self._jp_t0, self._jp_s0, self._jp_v = jp, t, s0, cruise
        return self._planned(t)

    def _planned(self, t: float) -> tuple[float, float, float]:
        jp = self._jp
        if jp is not None:
            ds, sv, acc = jp.at(t - self._jp_t0)
            return min(self.length, self._jp_s0 + ds), sv, acc
        return trapezoid_at(t, self.length, self._jp_v, self._accel)

