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

__all__ = ["CornerArc", "LegSchedule"]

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


class CornerArc:
    """The carrot's turn through a waypoint flown through: the circle tangent to both legs at
    ``r`` m from the corner (PX4's turn model, whose speed :func:`~mavfc.lib.jerk_profile.corner_speed`
    gives), flown at constant speed from the tangent point on the leg in to the one on the leg out.

    With unit leg directions ``d_in``, ``d_out`` (turning by ``phi``), the circle's radius is
    ``r / tan(phi / 2)`` and its centre lies ``radius`` inside the turn from the first tangent point.
    """

    __slots__ = ("t0", "t_end", "exit", "speed", "_p0", "_n", "_d", "_r")

    def __init__(self, corner: tuple[float, float, float], d_in: tuple[float, float, float],
                 d_out: tuple[float, float, float], r: float, speed: float, t0: float) -> None:
        c = max(-1.0, min(1.0, d_in[0] * d_out[0] + d_in[1] * d_out[1] + d_in[2] * d_out[2]))
        phi = math.acos(c)  # the turn; 0 < phi < pi (the caller stops for a straight on or a reversal)
        self._r = r / math.tan(0.5 * phi)
        # the unit normal towards the inside of the turn: d_out less its part along d_in
        nx, ny, nz = d_out[0] - c * d_in[0], d_out[1] - c * d_in[1], d_out[2] - c * d_in[2]
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        self._n = (nx / nn, ny / nn, nz / nn)
        self._d = d_in
        self._p0 = (corner[0] - r * d_in[0], corner[1] - r * d_in[1], corner[2] - r * d_in[2])
        self.exit = (corner[0] + r * d_out[0], corner[1] + r * d_out[1], corner[2] + r * d_out[2])
        self.speed = speed
        self.t0 = t0
        self.t_end = t0 + self._r * phi / speed

    def at(self, t_s: float) -> tuple[tuple[float, float, float], tuple[float, float, float],
                                     tuple[float, float, float]]:
        """(position, velocity, acceleration) of the carrot at ``t_s`` (clamped to the arc)."""
        r, v, n, d, p0 = self._r, self.speed, self._n, self._d, self._p0
        f = max(0.0, min(t_s, self.t_end) - self.t0) * v / r
        cf, sf = math.cos(f), math.sin(f)
        # p0 + r (1 - cos f) n + r sin f d: on the circle through p0 tangent to d, centre p0 + r n
        a, b = r * (1.0 - cf), r * sf
        pos = (p0[0] + a * n[0] + b * d[0], p0[1] + a * n[1] + b * d[1], p0[2] + a * n[2] + b * d[2])
        vel = (v * (sf * n[0] + cf * d[0]), v * (sf * n[1] + cf * d[1]), v * (sf * n[2] + cf * d[2]))
        k = v * v / r
        acc = (k * (cf * n[0] - sf * d[0]), k * (cf * n[1] - sf * d[1]), k * (cf * n[2] - sf * d[2]))
        return pos, vel, acc
