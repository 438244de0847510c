"""The paper's straight-line trajectory follower, with its end-point bug fixed.

The paper keeps two queues: ``points`` (waypoints still to visit) and ``line`` (intermediate
points of the current leg). Each control step:

1. ``line`` not empty: target its front point; pop it once the vehicle is within the radius.
2. else ``points`` not empty: pop the next waypoint ``end``, take ``start`` = the current
   position, fill ``line`` with evenly spaced points from ``start`` to ``end``.
3. else: hold.

What is fixed or extended here, and why:

* **The leg includes its end point.** The paper generates ``start + i (end - start) / N`` for
  ``i = 0 .. N-1``, which never targets ``end`` itself, so every leg stops one step short. Here
  ``i = 1 .. N`` and the last point *is* ``end`` (the same object, bit-exact). ``start`` itself
  is left out: the vehicle is already there.
* **Hold the last waypoint, not the current position**, after the last leg, so the vehicle
  settles exactly where the mission ended rather than wherever it happened to be when the last
  point was accepted.
* **Spacing by distance** (``sample_spacing_m``, default 0.25 m) instead of a fixed count, so
  long and short legs get the same carrot step: ``N = ceil(length / spacing)`` (at least 1).
* **Per-waypoint acceptance radius and hold time.** A waypoint is reached as soon as the vehicle
  is within its radius (NaN = the default ``acceptance_radius_m``), checked every step, whatever
  is left of the line (so a large "fly-by" radius takes effect); the follower then holds it until
  ``hold_time_s`` has elapsed on the caller's clock (``t_s`` is passed in; no clock is read).
  Intermediate points use the default radius.
* **Implicit line queue.** ``line`` is represented by (start, end, N, index of the front) and
  points are computed on demand: identical behaviour to a deque of points, no memory per point,
  so a fine spacing on a long leg costs nothing.
* Several points may be popped in one step (the paper pops one): with a fine spacing and a slow
  caller the carrot would otherwise lag behind the vehicle.

**Cruise mode** (``set_cruise_speed(v > 0)``, off by default = the paper's algorithm). Jumping
the carrot point to point only as the vehicle reaches each one makes the vehicle crawl (the
position error never exceeds about one spacing, so the speed is about spacing x position gain).
In cruise mode the line points are popped by *schedule* instead of by proximity: point i (at
``s_i = i * step`` along the leg) is popped once ``t >= t_leg_start + s_i / v``, but only while
the point after it is no more than ``lookahead_m`` ahead of the vehicle's along-track position.
So the carrot advances along the line at the cruise speed, waits for a vehicle that falls
behind, and never passes the waypoint (which is left only by acceptance). Popping by proximity
as well would let a follower that uses the feed-forward push the carrot faster than the
schedule (the carrot always sits one radius ahead of it), so proximity pops are not used in
this mode. :attr:`target_velocity` is then the leg direction times the cruise speed (a
feed-forward for the position controller), and zero once the carrot sits on the waypoint or
while holding. Choose ``sample_spacing_m`` about ``v * dt`` of the calling loop (e.g. 0.04 m at
2 m/s and 50 Hz) so the carrot moves smoothly, and ``lookahead_m`` about ``v / kp_position`` so
the feed-forward and the position error agree when the carrot stops at the waypoint. This is
the discrete algorithm with time-driven pops rather than a continuous carrot, so the paper's
mode stays a special case of the same code path.

**Speed along a leg** (cruise mode, :mod:`mavfc.lib.leg_schedule`): every leg starts and ends at
rest. With an acceleration (``set_acceleration``, PX4's ``MPC_ACC_HOR``) the schedule is a
trapezoid; with a jerk limit as well (``set_jerk``, ``MPC_JERK_AUTO``) an S-curve whose
acceleration ramps in and out. A cruise speed changed in the middle of a leg re-plans the rest of
it from where the carrot is and how fast it goes.

**Flying through a waypoint** (``set_fly_through``, off by default; PX4's missions): a waypoint
with no hold time, not named in ``set_waypoints``' ``stops``, is not stopped at where
:mod:`mavfc.lib.corner` allows: the leg ends where the turn begins, at the turn's speed, and the
carrot rounds the corner into the next leg without waiting for the vehicle.

Cost: ``update`` ~0.8 us per call in the common case (timeit best-of-5, dev VM).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

from mavfc.frames import Vec3
from mavfc.lib.corner import CornerArc, PassedCorner, plan_turn
from mavfc.lib.leg_schedule import LegSchedule

__all__ = ["LineTrajectory", "Waypoint"]

Waypoint = tuple[Vec3, float, float]  # (position NED m, acceptance radius m or NaN, hold time s)

_NAN = math.nan
_ZERO3: Vec3 = (0.0, 0.0, 0.0)


class LineTrajectory:
    """Waypoint follower producing a position target (and a velocity hint) each step.

    ``sample_spacing_m``: maximum distance between line points; ``acceptance_radius_m``: default
    waypoint radius and the radius of the intermediate points (paper mode); ``cruise_speed_m_s``:
    0 = the paper's algorithm, > 0 = cruise mode; ``lookahead_m``: cruise mode only, how far the
    carrot may run ahead of the vehicle along the leg.
    """

    __slots__ = ("_spacing", "_radius", "_lookahead", "_cruise", "_accel", "_jerk", "_sched", "_leg_v", "_leg_a",
                 "_turn_acc", "_max_dz", "_stops", "_pending",
                 "_turn_r", "_turn_out", "_arc",
                 "_target_acc",
                 "_wps", "_next", "_cur", "_reached",
                 "_leg_n", "_leg_i", "_leg_start", "_leg_end", "_leg_step", "_leg_dir",
                 "_leg_r2", "_holding", "_hold_until", "_finished", "_target", "_target_vel",
                 "_latched", "_keep_holding")

    def __init__(self, sample_spacing_m: float = 0.25, acceptance_radius_m: float = 0.1,
                 cruise_speed_m_s: float = 0.0, lookahead_m: float = 1.0) -> None:
        sp = float(sample_spacing_m)
        if not 0.0 < sp < math.inf:
            raise ValueError(f"sample_spacing_m must be > 0, got {sample_spacing_m!r}")
        r = float(acceptance_radius_m)
        if not 0.0 < r < math.inf:
            raise ValueError(f"acceptance_radius_m must be > 0, got {acceptance_radius_m!r}")
        self._spacing = sp
        self._radius = r
        self._lookahead = 1.0
        self._cruise = 0.0
        self._accel = 0.0
        self._jerk = 0.0
        self._sched = LegSchedule()  # the current leg's speed along it (cruise mode)
        self._turn_acc = 0.0  # fly through waypoints at this centripetal acceleration (0 = stop at each)
        self._max_dz = 0.0
        self._stops: frozenset[int] = frozenset()
        self._turn_r = 0.0  # the current leg ends this far before its waypoint, where its turn begins
        self._turn_out: Vec3 = _ZERO3
        self._arc: CornerArc | None = None  # the carrot is turning through a waypoint
        self._leg_v = 0.0
        self._leg_a = 0.0
        self._target_acc: Vec3 = _ZERO3
        self.set_cruise_speed(cruise_speed_m_s)
        self.set_lookahead(lookahead_m)
        self._wps: tuple[Waypoint, ...] = ()
        self._reached: list[int] = []
        self._latched: Vec3 | None = None
        self._keep_holding = False
        self._target: Vec3 = (_NAN, _NAN, _NAN)
        self._target_vel: Vec3 = _ZERO3
        self._clear_progress()

    # ------------------------------------------------------------------ configuration

    def set_cruise_speed(self, m_s: float) -> None:
        """Carrot speed along a leg (m/s); 0, negative or NaN = off (the paper's algorithm)."""
        v = float(m_s)
        self._cruise = v if 0.0 < v < math.inf else 0.0

    def set_acceleration(self, m_s2: float) -> None:
        """Cruise mode: ramp the carrot speed up from rest at the start of each leg and down to rest
        at its end with this acceleration (m/s^2; 0 = constant speed). Without it the vehicle reaches
        each corner still moving at cruise speed and overshoots into the next leg."""
        v = float(m_s2)
        self._accel = v if 0.0 < v < math.inf else 0.0

    def set_jerk(self, m_s3: float) -> None:
        """Cruise mode with an acceleration: limit its rate of change too (m/s^3; 0 = unlimited, the
        trapezoid). PX4's ``MPC_JERK_AUTO``: the carrot's acceleration ramps in and out instead of
        jumping, so the vehicle, which cannot change its tilt instantly, follows the braking into a
        waypoint instead of running past it (:mod:`mavfc.lib.jerk_profile`). Applies from the next
        leg, as does a new acceleration; a new cruise speed re-plans the rest of the current leg
        from the carrot's speed at that moment."""
        v = float(m_s3)
        self._jerk = v if 0.0 < v < math.inf else 0.0

    def set_fly_through(self, turn_accel_m_s2: float, max_climb_m: float) -> None:
        """Cruise mode with an acceleration: fly through the waypoints that allow it (module
        docstring) instead of stopping at each, turning at most at ``turn_accel_m_s2`` (PX4:
        ``MPC_XY_TRAJ_P`` x ``MPC_ACC_HOR``; 0 = stop at every waypoint, the default) where the
        next leg climbs or sinks by less than ``max_climb_m``. Applies from the next leg."""
        v = float(turn_accel_m_s2)
        self._turn_acc = v if 0.0 < v < math.inf else 0.0
        self._max_dz = max(0.0, float(max_climb_m))

    def set_lookahead(self, m: float) -> None:
        """Cruise mode: how far the carrot may run ahead of the vehicle (m)."""
        v = float(m)
        if not 0.0 < v < math.inf:
            raise ValueError(f"lookahead_m must be > 0, got {m!r}")
        self._lookahead = v

    def hold_schedule(self, dt_s: float) -> None:
        """Cruise mode: keep the scheduled carrot where it is for ``dt_s`` more seconds of the
        current leg (the leg's clock starts that much later). PX4's "yaw first" (``MPC_YAW_MODE``
        4) holds a leg this way until the heading is turned; a hold at a reached waypoint, or no
        leg, is not affected."""
        if self._leg_n and dt_s > 0.0 and math.isfinite(dt_s):
            self._sched.t0 += dt_s

    def keep_holding(self, keep: bool) -> None:
        """While ``keep`` is True a reached waypoint is held beyond its hold time: the caller's own
        acceptance condition for the waypoint being flown to (the navigator's is PX4's heading
        acceptance of a waypoint with a yaw). Set it before each ``update``; it applies from then on."""
        self._keep_holding = bool(keep)

    def set_waypoints(self, waypoints: Sequence[Waypoint], stops: Collection[int] = ()) -> None:
        """Replace the mission and restart from its first waypoint.

        Each item is ``(position NED m, acceptance radius m or NaN = default, hold time s)``;
        ``stops``: indices of the waypoints to stop at even when they could be flown through (the
        navigator's: a waypoint with a heading to reach). Raises ValueError for a non-finite
        position, a non-positive radius or a negative hold.
        """
        wps: list[Waypoint] = []
        for i, item in enumerate(waypoints):
            pos, radius, hold = item
            p = (float(pos[0]), float(pos[1]), float(pos[2]))
            if not all(math.isfinite(c) for c in p):
                raise ValueError(f"waypoint {i}: non-finite position {pos!r}")
            r = float(radius)
            if r != r:
                r = self._radius
            if not 0.0 < r < math.inf:
                raise ValueError(f"waypoint {i}: acceptance radius must be > 0, got {radius!r}")
            h = float(hold)
            if h != h:
                h = 0.0
            if h < 0.0:
                raise ValueError(f"waypoint {i}: hold time must be >= 0, got {hold!r}")
            wps.append((p, r, h))
        self._wps = tuple(wps)
        self._stops = frozenset(stops)
        self._clear_progress()

    def _clear_progress(self) -> None:
        self._next = 0
        self._cur = 0 if self._wps else -1
        self._reached = []
        self._leg_n = 0
        self._leg_i = 0
        self._leg_start = _ZERO3
        self._leg_end = _ZERO3
        self._leg_step = 0.0
        self._leg_dir = _ZERO3
        self._leg_r2 = 0.0
        self._pending: PassedCorner | None = None  # flown through, not yet reached by the vehicle
        self._arc = None
        self._holding = False
        self._hold_until = 0.0
        self._finished = not self._wps
        self._latched = None
        self._target_vel = self._target_acc = _ZERO3

    # ------------------------------------------------------------------ state

    @property
    def current_index(self) -> int:
        """Index of the waypoint being flown to (or held at); the last one once finished; -1 if
        there are no waypoints."""
        return self._cur

    @property
    def reached(self) -> tuple[int, ...]:
        """Indices of the waypoints reached so far, in order."""
        return tuple(self._reached)

    @property
    def reached_index(self) -> int:
        """Last waypoint reached, -1 if none yet."""
        return self._reached[-1] if self._reached else -1

    @property
    def finished(self) -> bool:
        """All waypoints reached and the last hold time elapsed (True with no waypoints)."""
        return self._finished

    @property
    def holding(self) -> bool:
        """Holding at a reached waypoint (its hold time not yet elapsed)."""
        return self._holding

    @property
    def target(self) -> Vec3:
        """The position target of the last update (NaN before the first)."""
        return self._target

    @property
    def target_acceleration(self) -> Vec3:
        """Acceleration feed-forward of the carrot (trapezoidal cruise mode), else zero."""
        return self._target_acc

    @property
    def target_velocity(self) -> Vec3:
        """Velocity feed-forward hint for the last target: leg direction x cruise speed while the
        carrot moves along a leg in cruise mode; zero otherwise."""
        return self._target_vel

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self._wps

    # ------------------------------------------------------------------ update

    def _point(self, i: int) -> Vec3:
        if i >= self._leg_n:
            return self._leg_end  # exactly the waypoint, no round-off
        k = i / self._leg_n
        s = self._leg_start
        e = self._leg_end
        return (s[0] + k * (e[0] - s[0]), s[1] + k * (e[1] - s[1]), s[2] + k * (e[2] - s[2]))

    def _start_leg(self, pos: Vec3, t_s: float, v0: float = 0.0, exact: bool = False) -> None:
        # A leg after a reached waypoint starts at that waypoint, not wherever inside its acceptance
        # radius the vehicle happened to be: the flown path is then the straight line between the
        # waypoints, not a chain of lines offset by up to one radius. The first leg starts at the
        # vehicle (the paper's start = current position); a leg after a waypoint flown through
        # starts where the carrot left the turn (``pos``, ``exact``), moving at ``v0``.
        if not exact and self._reached and self._reached[-1] == self._next - 1:
            pos = self._wps[self._next - 1][0]
        end, radius, _ = self._wps[self._next]
        self._cur = self._next
        self._next += 1
        dx = end[0] - pos[0]
        dy = end[1] - pos[1]
        dz = end[2] - pos[2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        d = (dx / length, dy / length, dz / length) if length > 0.0 else _ZERO3
        v_end, r_turn, self._turn_out = self._through(self._cur, d, length)
        self._turn_r = r_turn
        if r_turn > 0.0:  # the line ends where the turn begins, r_turn before the waypoint
            end = (end[0] - r_turn * d[0], end[1] - r_turn * d[1], end[2] - r_turn * d[2])
            length -= r_turn
        n = max(1, math.ceil(length / self._spacing - 1e-9))
        self._leg_n = n
        self._leg_i = 1
        self._leg_start = (float(pos[0]), float(pos[1]), float(pos[2]))
        self._leg_end = end
        self._leg_step = length / n
        self._leg_dir = d
        self._leg_r2 = radius * radius
        self._sched.start(length, t_s, self._cruise, self._accel, self._jerk, v0, v_end)

    def _through(self, i: int, d_in: Vec3, length: float) -> tuple[float, float, Vec3]:
        """:func:`mavfc.lib.corner.plan_turn` at waypoint ``i``, or a stop where one is due."""
        wps = self._wps
        if (self._turn_acc <= 0.0 or self._accel <= 0.0 or self._cruise <= 0.0 or i + 1 >= len(wps)
                or wps[i][2] > 0.0 or i in self._stops):
            return 0.0, 0.0, (0.0, 0.0, 0.0)
        return plan_turn(wps[i][0], wps[i][1], d_in, length, wps[i + 1][0], self._turn_acc, self._accel,
                         self._jerk, self._max_dz)

    def _reach(self, i: int) -> None:
        """Waypoint ``i`` reached, after the one flown through before it, if still pending."""
        if self._pending is not None:
            self._reached.append(self._pending.index)
            self._pending = None
        self._reached.append(i)

    def _pass_waypoint(self, inside: bool) -> None:
        """The carrot leaves the current waypoint for the next leg: reached now if the vehicle is
        within its radius, else once it is or is past the corner."""
        if inside:
            self._reach(self._cur)
            return
        if self._pending is not None:
            self._reached.append(self._pending.index)
        p, radius, _ = self._wps[self._cur]
        self._pending = PassedCorner(self._cur, p, radius, self._leg_dir, self._turn_out)

    def update(self, position: Vec3, t_s: float) -> Vec3:
        """Advance the queues for the vehicle at ``position`` (NED m) at time ``t_s`` (s, the
        caller's clock) and return the position target."""
        px, py, pz = position
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            # no usable position: keep the previous target (NaN = unset before the first), do not
            # advance; the position controller treats a NaN target as "hold velocity zero"
            self._target_vel = self._target_acc = _ZERO3
            return self._target
        r2_line = self._radius * self._radius
        cruise = self._cruise
        pending = self._pending
        if pending is not None and pending.passed(px, py, pz):
            self._reached.append(pending.index)
            self._pending = None
        # Each pass either returns or changes state (leg -> hold -> next leg), so the loop ends.
        while True:
            arc = self._arc
            if arc is not None:
                if t_s < arc.t_end:
                    self._target, self._target_vel, self._target_acc = arc.at(t_s)
                    return self._target
                self._arc = None  # out of the turn: on along the next leg
                self._start_leg(arc.exit, arc.t_end, arc.speed, exact=True)
                continue
            if self._leg_n:
                end = self._leg_end
                ex = end[0] - px
                ey = end[1] - py
                ez = end[2] - pz
                inside = ex * ex + ey * ey + ez * ez <= self._leg_r2
                through = cruise > 0.0 and self._sched.v_end > 0.0
                if not inside or through:
                    n = self._leg_n
                    i = self._leg_i
                    if cruise > 0.0:
                        # schedule-driven carrot, at most lookahead ahead (along the leg)
                        s0 = self._leg_start
                        d = self._leg_dir
                        s_veh = (px - s0[0]) * d[0] + (py - s0[1]) * d[1] + (pz - s0[2]) * d[2]
                        step = self._leg_step
                        sched = self._sched
                        due, self._leg_v, self._leg_a = sched.at(t_s, cruise)
                        limit = s_veh + self._lookahead
                        if through and t_s >= sched.arrival_s and sched.length <= limit:
                            # the carrot is where the turn begins: round it, or straight on
                            wp = self._wps[self._cur][0]
                            wx, wy, wz = wp[0] - px, wp[1] - py, wp[2] - pz
                            self._pass_waypoint(wx * wx + wy * wy + wz * wz <= self._leg_r2)
                            if self._turn_r > 0.0:
                                self._leg_n = 0
                                self._arc = CornerArc(wp, self._leg_dir, self._turn_out, self._turn_r,
                                                      max(sched.end_speed, 1e-3), sched.arrival_s)
                            else:
                                self._start_leg(wp, sched.arrival_s, sched.end_speed, exact=True)
                            continue
                        while i < n and i * step <= due and (i + 1) * step <= limit:
                            i += 1
                    else:
                        # the paper: pop the front once the vehicle is within the radius of it
                        while i < n:
                            fx, fy, fz = self._point(i)
                            dx = fx - px
                            dy = fy - py
                            dz = fz - pz
                            if dx * dx + dy * dy + dz * dz > r2_line:
                                break
                            i += 1
                    self._leg_i = i
                    if i >= n and not through:
                        self._target = end
                        self._target_vel = self._target_acc = _ZERO3
                    else:
                        self._target = self._point(i)
                        if cruise > 0.0:
                            d = self._leg_dir
                            v = self._leg_v
                            self._target_vel = (d[0] * v, d[1] * v, d[2] * v)
                            a = self._leg_a
                            self._target_acc = (d[0] * a, d[1] * a, d[2] * a)
                        else:
                            self._target_vel = self._target_acc = _ZERO3
                    return self._target
                # within the waypoint's acceptance radius: reached (whatever is left of the line)
                self._leg_n = 0
                self._reach(self._cur)
                self._holding = True
                self._hold_until = t_s + self._wps[self._cur][2]
                continue
            if self._holding:
                if t_s < self._hold_until or self._keep_holding:
                    self._target = self._leg_end
                    self._target_vel = self._target_acc = _ZERO3
                    return self._target
                self._holding = False
                continue
            if self._next < len(self._wps):
                self._start_leg((px, py, pz), t_s)
                continue
            # nothing left: hold the last waypoint exactly (or where we were, with no mission)
            self._finished = True
            if self._wps:
                self._target = self._wps[-1][0]
            else:
                if self._latched is None:
                    self._latched = (float(px), float(py), float(pz))
                self._target = self._latched
            self._target_vel = self._target_acc = _ZERO3
            return self._target
