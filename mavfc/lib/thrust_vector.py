"""The thrust vector of the position strategies: a wanted horizontal acceleration and the vertical
loop's thrust in, tilt and collective out, with PX4's limits and priorities.

Why a file of its own: every horizontal strategy (:mod:`mavfc.lib.position_control`) ends in the
same mapping and the same limits, and a new strategy should get them by construction, not by
copying. This is pure maths (a kernel: compiled with mypyc at install, ``mavfc/kernels.py``).

Sign conventions (tested): the body z axis is tilted against the wanted acceleration, so in the
heading frame (x forward, y right):

* accelerate **forward** (+x) -> **negative pitch** (nose down); positive pitch = nose up =
  accelerate backwards;
* accelerate **right** (+y, east at yaw 0) -> **positive roll** (right side down).

Exactly, for a wanted horizontal acceleration of direction ``(d_f, d_r)`` and a tilt angle ``t``
the body z axis in the heading frame is ``(-sin t d_f, -sin t d_r, cos t)``, hence
``roll = asin(sin t d_r)`` and ``pitch = atan2(-sin t d_f, cos t)``; ``cos(roll) cos(pitch) =
cos t``.

Thrust shaping of ``(a_xy, thr_z)``, shared by both strategies (PX4 ``PositionControl``):

* **Tilt from horizontal acceleration and g only** (PX4's default ``MPC_ACC_DECOUPLE``):
  ``tan t = |a_xy| / g``, limited to ``tilt_limit``. A vertical transient then does not wobble
  the attitude.
* **Tilt compensation**: the wanted vertical thrust component ``thr_z`` is divided by
  ``cos(roll) cos(pitch)`` so climbing does not sag when tilted; the tilt limit (< 90 deg, clamped
  to 89) caps the division.
* **Vertical priority with a horizontal margin** (``MPC_THR_XY_MARG``, default 0.3): ``thr_z`` is
  clamped to ``[min, sqrt(max^2 - min(thr_xy, margin)^2)]``; the horizontal thrust then gets what
  is left of ``max``, and the tilt is reduced accordingly (never above the tilt limit).
* Collective thrust in ``[min_norm, max_norm]``.

``constrain_xy`` is PX4's ``ControlMath::constrainXY``, the speed limit that keeps the position
correction before the feed-forward.
"""

from __future__ import annotations

import math

from mavfc.frames import GRAVITY_M_S2

__all__ = ["PositionControlBase", "attitude_from_acceleration", "constrain_xy", "sign"]

_G = GRAVITY_M_S2
_sqrt = math.sqrt
_cos, _sin, _asin, _atan2 = math.cos, math.sin, math.asin, math.atan2
_TILT_HARD_MAX = math.radians(89.0)


def attitude_from_acceleration(a_n: float, a_e: float, thr_z: float, yaw: float, tan_tilt_max: float,
                               thr_min: float, thr_max: float, xy_margin: float = 0.3
                               ) -> tuple[float, float, float, float, int]:
    """Map a wanted horizontal acceleration and vertical thrust to (roll, pitch, collective).

    ``a_n``, ``a_e``: wanted horizontal acceleration, NED (m/s^2). ``thr_z``: wanted *upward*
    thrust component (normalised, hover thrust = 1 g). Returns ``(roll, pitch, thrust, tan_tilt,
    vertical_saturation)`` where ``tan_tilt`` is the tangent of the tilt finally produced and
    ``vertical_saturation`` is +1 when ``thr_z`` had to be cut (top) and -1 when raised (bottom).
    See the module docstring for the signs and priorities.
    """
    a_h = _sqrt(a_n * a_n + a_e * a_e)
    tan_t = a_h / _G
    if tan_t > tan_tilt_max:
        tan_t = tan_tilt_max
    vsat = 0
    tz = thr_z
    if tz > thr_max:
        tz, vsat = thr_max, 1
    elif tz < thr_min:
        tz, vsat = thr_min, -1
    th_des = tz * tan_t
    # keep a horizontal margin: vertical may use at most sqrt(max^2 - min(th, margin)^2)
    alloc = th_des if th_des < xy_margin else xy_margin
    zmax2 = thr_max * thr_max - alloc * alloc
    zmax = _sqrt(zmax2) if zmax2 > 0.0 else 0.0
    if tz > zmax:
        tz, vsat = zmax, 1
    # horizontal: what is left of max, and never beyond the tilt limit at the final tz
    left2 = thr_max * thr_max - tz * tz
    th_left = _sqrt(left2) if left2 > 0.0 else 0.0
    th = th_des
    if th > th_left:
        th = th_left
    if th > tz * tan_tilt_max:
        th = tz * tan_tilt_max
    if tz > 0.0:
        tan_t = th / tz
    thrust = _sqrt(th * th + tz * tz)
    thrust = thr_max if thrust > thr_max else (thr_min if thrust < thr_min else thrust)
    if a_h > 0.0:
        cos_t = 1.0 / _sqrt(1.0 + tan_t * tan_t)
        sin_t = tan_t * cos_t
        dn = a_n / a_h
        de = a_e / a_h
        cy = _cos(yaw)
        sy = _sin(yaw)
        d_f = cy * dn + sy * de
        d_r = -sy * dn + cy * de
        s = sin_t * d_r
        roll = _asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        pitch = _atan2(-sin_t * d_f, cos_t)
    else:
        roll = 0.0
        pitch = 0.0 * yaw  # NaN yaw still propagates so the caller's NaN guard sees it
    return roll, pitch, thrust, tan_t, vsat


def sign(v: float) -> int:
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


class PositionControlBase:
    """The limits every position strategy shares (hover thrust, tilt, thrust range, horizontal
    margin) and the outputs the module reads after a call. Not a strategy on its own."""

    __slots__ = ("_hover", "_tilt_max", "_tan_tilt_max", "_thr_min", "_thr_max", "_xy_margin",
                 "_last", "_vsat", "_thr_z_out")

    def __init__(self) -> None:
        self._hover = 0.5
        self._tilt_max = math.radians(45.0)  # PX4 MPC_TILTMAX_AIR
        self._tan_tilt_max = math.tan(self._tilt_max)
        self._thr_min = 0.12  # PX4 MPC_THR_MIN
        self._thr_max = 1.0
        self._xy_margin = 0.3  # PX4 MPC_THR_XY_MARG
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)
        self._thr_z_out = self._hover

    def set_hover_thrust(self, norm: float) -> None:
        """Collective thrust that balances gravity: the output before the first valid update (level
        hover), which a NaN on the very first call returns. Clamped to (0, 1]."""
        n = float(norm)
        if not n > 0.0:
            raise ValueError(f"hover thrust must be > 0, got {norm!r}")
        self._hover = 1.0 if n > 1.0 else n

    def set_tilt_limit(self, rad: float) -> None:
        """Maximum tilt from vertical (rad), clamped to [0, 89 deg]."""
        r = abs(float(rad))
        r = 0.0 if r != r else (_TILT_HARD_MAX if r > _TILT_HARD_MAX else r)
        self._tilt_max = r
        self._tan_tilt_max = math.tan(r)

    def set_thrust_limits(self, min_norm: float, max_norm: float) -> None:
        lo = max(0.0, min(1.0, float(min_norm)))
        hi = max(0.0, min(1.0, float(max_norm)))
        if hi < lo:
            raise ValueError(f"max thrust {max_norm!r} below min thrust {min_norm!r}")
        self._thr_min = lo
        self._thr_max = hi

    def set_thrust_xy_margin(self, norm: float) -> None:
        """Horizontal thrust kept available when the vertical loop asks for full thrust."""
        self._xy_margin = max(0.0, min(1.0, float(norm)))

    @property
    def hover_thrust(self) -> float:
        return self._hover

    @property
    def tilt_limit(self) -> float:
        return self._tilt_max

    @property
    def last_output(self) -> tuple[float, float, float]:
        return self._last

    @property
    def vertical_thrust(self) -> float:
        """The vertical component of the last thrust vector, after the thrust limits and the
        horizontal margin: what the vertical loop's ``thr_z`` became."""
        return self._thr_z_out

    @property
    def vertical_saturation(self) -> int:
        """+1: the last ``thr_z`` was cut (top / horizontal margin), -1: raised to the minimum."""
        return self._vsat


def constrain_xy(v0x: float, v0y: float, v1x: float, v1y: float, vmax: float) -> tuple[float, float]:
    """``v0 + v1`` limited to ``vmax`` in magnitude, giving priority to ``v0`` (PX4 constrainXY):
    if ``v0`` alone exceeds the limit it is scaled down and ``v1`` dropped; otherwise the largest
    ``t`` in [0, 1] with ``|v0 + t v1| = vmax`` is used."""
    sx = v0x + v1x
    sy = v0y + v1y
    if sx * sx + sy * sy <= vmax * vmax:
        return sx, sy
    n0 = _sqrt(v0x * v0x + v0y * v0y)
    if n0 >= vmax:
        if n0 == 0.0:
            return 0.0, 0.0
        k = vmax / n0
        return v0x * k, v0y * k
    a = v1x * v1x + v1y * v1y
    if not a > 0.0:
        return sx, sy  # only reachable with NaN input: let the caller's NaN guard see it
    b = 2.0 * (v0x * v1x + v0y * v1y)
    c = n0 * n0 - vmax * vmax
    disc = b * b - 4.0 * a * c
    t = (-b + _sqrt(disc if disc > 0.0 else 0.0)) / (2.0 * a)
    return v0x + t * v1x, v0y + t * v1y
