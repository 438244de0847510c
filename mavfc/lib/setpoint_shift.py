"""An offset on the autonomous modes' setpoint after an estimator reset, slewed back to zero: pure
maths, no bus or clock.

Why: when the estimator jumps its position by ``delta`` (a GPS reset after a glitch, a new vision
frame), a setpoint that stays where it was is suddenly ``delta`` away from the vehicle's estimate,
and the position controller flies the jump at once: a 3 m reset is a 3 m/s dart at full tilt.
PX4's flight tasks move their setpoint by the same delta (``_ekfResetHandlerPositionXY`` / ``Z``),
so the vehicle carries on as it was, and their smoothing then brings it onto the mode's target.
Here the navigator adds this offset to the mode's target: it starts at ``delta`` and shrinks on
the jerk-limited S-curve of a leg (:func:`mavfc.lib.jerk_profile.plan`: up to a cruise speed,
``MPC_ACC_HOR``, ``MPC_JERK_AUTO``), so the vehicle makes up the reset as it would fly a leg of
that length. Horizontal and vertical parts are slewed separately, each with its own speed; a
second reset re-plans from the offset's speed. :attr:`velocity` is the offset's rate of change,
the feed-forward that goes with it.
"""

from __future__ import annotations

import math

from mavfc.frames import Vec3
from mavfc.lib.jerk_profile import JerkProfile, plan

__all__ = ["SetpointShift"]


class _Axis:
    """One part of the offset (horizontal: 2-D, vertical: 1-D) shrinking along its own direction."""

    __slots__ = ("dir", "dist", "plan", "t")

    def __init__(self) -> None:
        self.dir: tuple[float, ...] = ()
        self.dist = 0.0  # the offset's length when planned
        self.plan: JerkProfile | None = None
        self.t = 0.0  # time since planned

    def now(self) -> tuple[float, float]:
        """(length left, speed it shrinks at)."""
        if self.plan is None:
            return self.dist, 0.0
        s, v, _ = self.plan.at(self.t)
        return max(0.0, self.dist - s), v

    def advance(self, dt_s: float) -> tuple[float, float] | None:
        """Move ``dt_s`` s along the plan: (length left, speed), both 0 once it is over; None
        without a plan."""
        if self.plan is None:
            return None
        self.t += dt_s
        if self.t >= self.plan.duration:
            return 0.0, 0.0
        return self.now()

    def set(self, vec: tuple[float, ...], v0: float, speed: float, accel: float, jerk: float) -> None:
        d = math.sqrt(sum(c * c for c in vec))
        self.t = 0.0
        if d <= 0.0:
            self.dir, self.dist, self.plan = (), 0.0, None
            return
        self.dir = tuple(c / d for c in vec)
        self.dist = d
        self.plan = plan(d, v0, speed, accel, jerk)


class SetpointShift:
    """The offset (NED m) and its velocity; zero until :meth:`add`."""

    __slots__ = ("offset", "velocity", "_xy", "_z")

    def __init__(self) -> None:
        self.offset: Vec3 = (0.0, 0.0, 0.0)
        self.velocity: Vec3 = (0.0, 0.0, 0.0)
        self._xy = _Axis()
        self._z = _Axis()

    @property
    def active(self) -> bool:
        o = self.offset
        return o[0] != 0.0 or o[1] != 0.0 or o[2] != 0.0

    def clear(self) -> None:
        self.offset = self.velocity = (0.0, 0.0, 0.0)
        self._xy = _Axis()
        self._z = _Axis()

    def add(self, delta: Vec3, speed_xy: float, speed_z: float, accel: float, jerk: float) -> None:
        """The estimate jumped by ``delta``: the setpoint moves with it, and what is left of the
        offset is planned back to zero from the speed it already shrinks at (along the new
        direction). Non-finite parts are ignored."""
        d = tuple(c if math.isfinite(c) else 0.0 for c in delta)
        o = tuple(a + b for a, b in zip(self.offset, d))
        v = self.velocity
        j = jerk if jerk > 0.0 else 1.0e6  # no jerk limit: steps of acceleration
        hxy = math.hypot(o[0], o[1])
        vxy = max(0.0, -(v[0] * o[0] + v[1] * o[1]) / hxy) if hxy > 0.0 else 0.0
        vz = max(0.0, -v[2] * o[2] / abs(o[2])) if o[2] != 0.0 else 0.0
        self._xy.set((o[0], o[1]), vxy, speed_xy, accel, j)
        self._z.set((o[2],), vz, speed_z, accel, j)
        self.offset = o  # type: ignore[assignment]

    def step(self, dt_s: float) -> None:
        """Shrink the offset by ``dt_s`` s along its plan; it ends at rest exactly at zero."""
        if not self.active or not dt_s > 0.0:
            self.velocity = (0.0, 0.0, 0.0)
            return
        ox, oy, oz = self.offset
        vx = vy = vz = 0.0
        xy = self._xy.advance(dt_s)
        if xy is not None:
            (left, sp), d = xy, self._xy.dir
            ox, oy = d[0] * left, d[1] * left
            vx, vy = -d[0] * sp, -d[1] * sp
        z = self._z.advance(dt_s)
        if z is not None:
            (left, sp), d = z, self._z.dir
            oz, vz = d[0] * left, -d[0] * sp
        self.offset = (ox, oy, oz)
        self.velocity = (vx, vy, vz)
