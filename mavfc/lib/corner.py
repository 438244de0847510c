"""Flying through a waypoint (PX4's missions): whether and how fast, the carrot's turn, and when
the vehicle has passed it. Pure maths, no bus or clock; :mod:`mavfc.lib.trajectory` uses it.

Why: stopping at every waypoint, as the paper's follower does, makes a path of many waypoints
(a survey, a route) a series of stops. PX4 does not stop at a waypoint with no hold time whose
next leg keeps the altitude: it turns on the circle tangent to both legs at the acceptance radius
from the waypoint, at the speed whose centripetal acceleration is ``MPC_XY_TRAJ_P`` x
``MPC_ACC_HOR`` (:func:`~mavfc.lib.jerk_profile.corner_speed`), and no faster than it can stop
from within the next leg. Here the leg's line ends at the first tangent point, the carrot rounds
the circle at that speed (:class:`CornerArc`, its centripetal acceleration the feed-forward) and
the next leg starts at the second. The waypoint counts as reached once the vehicle is within its
radius or past the corner (:class:`PassedCorner`), whichever comes first.
"""

from __future__ import annotations

import math

from mavfc.frames import Vec3
from mavfc.lib.jerk_profile import corner_speed, max_speed_from_distance

__all__ = ["CornerArc", "PassedCorner", "plan_turn"]

_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_STRAIGHT_RAD = 1e-3  # a turn smaller than this is flown straight on, with no arc
_NO_TURN = (0.0, 0.0, _ZERO3)


def plan_turn(waypoint: Vec3, radius_m: float, d_in: Vec3, length_in: float, next_waypoint: Vec3,
              turn_accel: float, accel: float, jerk: float, max_climb_m: float) -> tuple[float, float, Vec3]:
    """The turn at ``waypoint``, reached along unit ``d_in`` on a line of ``length_in`` m and left
    for ``next_waypoint``: (the speed through it, 0 = stop there; how far before and after it the
    turn's tangent points lie, 0 = straight on; the unit direction of the leg out). The tangent
    points are ``radius_m`` from the corner, or half of the shorter leg; a next leg that climbs or
    sinks by ``max_climb_m`` or more is stopped for, as in PX4."""
    p, q = waypoint, next_waypoint
    dx, dy, dz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    out = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length_in <= 0.0 or out <= 0.0 or abs(dz) >= max_climb_m:
        return _NO_TURN
    d_out = (dx / out, dy / out, dz / out)
    turn = math.acos(max(-1.0, min(1.0, d_in[0] * d_out[0] + d_in[1] * d_out[1] + d_in[2] * d_out[2])))
    if turn < _STRAIGHT_RAD:
        return max_speed_from_distance(jerk, accel, out), 0.0, d_out
    r = min(radius_m, 0.5 * length_in, 0.5 * out)
    return min(corner_speed(d_in, d_out, r, turn_accel), max_speed_from_distance(jerk, accel, out - r)), r, d_out


class PassedCorner:
    """A waypoint the carrot has turned through but the vehicle has not yet reached: it is once
    within ``radius_m`` of it, or past the plane through it that halves the turn."""

    __slots__ = ("index", "_p", "_r2", "_n")

    def __init__(self, index: int, waypoint: Vec3, radius_m: float, d_in: Vec3, d_out: Vec3) -> None:
        self.index = index
        self._p = waypoint
        self._r2 = radius_m * radius_m
        self._n = (d_in[0] + d_out[0], d_in[1] + d_out[1], d_in[2] + d_out[2])  # the plane's normal

    def passed(self, px: float, py: float, pz: float) -> bool:
        p, n = self._p, self._n
        ex, ey, ez = px - p[0], py - p[1], pz - p[2]
        return ex * ex + ey * ey + ez * ez <= self._r2 or ex * n[0] + ey * n[1] + ez * n[2] >= 0.0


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
