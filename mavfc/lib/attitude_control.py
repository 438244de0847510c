"""Attitude controllers: attitude + setpoint in, body-rate setpoint (rad/s, FRD) out.

Two strategies behind one interface, selected by their stable id (``MC_ATT_CTRL``) through
:data:`ATTITUDE_CONTROLLERS`; each declares its own gains and reads them in ``configure``
(:mod:`mavfc.lib.strategy`)::

    update(q, roll_sp, pitch_sp, yaw_sp, yaw_rate_sp) -> (p_sp, q_sp, r_sp)

* ``q``: attitude, Hamilton ``(w, x, y, z)`` body FRD -> world NED. ``q`` and ``-q`` are the same
  attitude and give the same output (both classes are tested with a sign flip every step).
* ``roll_sp``, ``pitch_sp``: Euler ZYX tilt setpoint (rad). Positive roll = right side down,
  positive pitch = nose up. NaN = 0 (level).
* ``yaw_sp``: heading setpoint (rad). **NaN = no heading control**: the vehicle turns at
  ``yaw_rate_sp`` only (the paper's ANGLE mode, where yaw is rate-commanded).
* ``yaw_rate_sp``: yaw-rate feed-forward about the *world* vertical (rad/s, positive = nose
  right). NaN = 0. It is converted into body rates, so it stays correct when tilted: at roll phi
  a pure yaw turn needs body rates ``(0, sin(phi), cos(phi)) * yaw_rate`` (level pitch), not
  ``(0, 0, yaw_rate)``.
* Output components are clamped to ``+-max_roll_pitch_rad_s`` / ``+-max_yaw_rad_s``.

Defaults follow PX4 (MC_ROLL_P 6.5, MC_PITCH_P 6.5, MC_YAW_P 2.8, MC_ROLLRATE_MAX 220 deg/s,
MC_YAWRATE_MAX 200 deg/s, MC_YAW_WEIGHT 0.4). Both classes are stateless between calls (no
integrators), so they need no reset and can be swapped at any time without a bump.

Cost (timeit best-of-5, dev VM): Euler ~0.95 us, quaternion ~2.4 us per ``update``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Protocol, runtime_checkable

from mavfc.frames import Quat, Vec3, wrap_pi
from mavfc.lib.strategy import ParamGetter, Strategy, make_registry
from mavfc.param_decl import Param

__all__ = ["ATTITUDE_CONTROLLERS", "AttitudeController", "EulerAttitudeControl", "tilt_in_heading",
           "QuaternionAttitudeControl"]

_sin = math.sin
_cos = math.cos
_atan2 = math.atan2
_asin = math.asin
_acos = math.acos
_sqrt = math.sqrt
_INF_F = math.inf

_NEAR_ONE = 1.0 - 1e-5  # |component| of the tilt rotation beyond which the tilt is ~180 deg
_DEFAULT_KP: Vec3 = (6.5, 6.5, 2.8)
_DEFAULT_RP_MAX = math.radians(220.0)
_DEFAULT_YAW_MAX = math.radians(200.0)


#: The angle gains both laws read: one declaration, shared.
_ANGLE_GAINS: tuple[Param, ...] = (
    Param("MC_ROLL_P", 8.0, 0.0, 30.0, unit="1/s", description="Roll angle P gain (rate sp per rad)"),
    Param("MC_PITCH_P", 8.0, 0.0, 30.0, unit="1/s", description="Pitch angle P gain"),
    Param("MC_YAW_P", 3.0, 0.0, 30.0, unit="1/s", description="Yaw angle P gain"),
)


@runtime_checkable
class AttitudeController(Strategy, Protocol):
    """What the attitude-control module needs from a strategy (besides ``ID``, ``NAME``,
    ``PARAMS`` and ``configure``); the rate limits are the module's and come through the setter."""

    def update(self, q: Quat, roll_sp: float, pitch_sp: float, yaw_sp: float,
               yaw_rate_sp: float) -> Vec3: ...

    def set_gains(self, kp_roll: float, kp_pitch: float, kp_yaw: float) -> None: ...

    def set_rate_limits(self, max_roll_pitch_rad_s: float, max_yaw_rad_s: float) -> None: ...

    def set_yaw_brake(self, acc_rad_s2: float) -> None: ...


def _mag(v: float) -> float:
    v = abs(float(v))
    return math.inf if v != v else v


def _brake(rate: float, err: float, acc: float) -> float:
    """``rate`` (towards a heading ``err`` away) cut to ``sqrt(2 acc |err|)``: the fastest turn that
    can still stop on the heading with a yaw deceleration of ``acc``. Why: the P law asks
    ``kp * err``, which for a large step is more than a small yaw authority can brake from, so
    the turn overshoots by the braking distance (88 deg for a 180 deg step on the reference
    airframe, about 1.5 rad/s^2 of yaw authority)."""
    lim = _sqrt(2.0 * acc * abs(err))
    return lim if rate > lim else (-lim if rate < -lim else rate)


def tilt_in_heading(roll_sp: float, pitch_sp: float, d_yaw: float) -> tuple[float, float]:
    """The Euler roll/pitch, relative to the *current* heading, that point the thrust axis where the
    setpoint ``(roll_sp, pitch_sp, yaw_sp)`` points it, with ``d_yaw = yaw_sp - yaw``.

    Why: an attitude setpoint is an absolute attitude, so its tilt is in the frame of its own yaw.
    A law that tracks Euler roll and pitch (relative to the current heading) must rotate that tilt
    by the heading still to turn; without it a 180 deg yaw step tilts the vehicle the wrong way
    until the turn is done. Body z in the heading frame is ``(cos r sin p, -sin r, cos r cos p)``;
    rotate it by ``d_yaw`` about the vertical and read roll and pitch back."""
    cr = _cos(roll_sp)
    a = cr * _sin(pitch_sp)
    b = -_sin(roll_sp)
    c = cr * _cos(pitch_sp)
    cd, sd = _cos(d_yaw), _sin(d_yaw)
    a2 = cd * a - sd * b
    b2 = sd * a + cd * b
    s = -b2
    return _asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)), _atan2(a2, c)


class EulerAttitudeControl:
    """The paper's controller: independent P loops on roll and pitch error, yaw rate commanded.

    Euler-angle rates are formed per axis::

        roll_dot  = kp_roll  * wrap(roll_sp  - roll)
        pitch_dot = kp_pitch * (pitch_sp - pitch)
        yaw_dot   = yaw_rate_sp + kp_yaw * wrap(yaw_sp - yaw)     (second term only if yaw_sp set)

    (with a yaw setpoint, ``roll_sp``/``pitch_sp`` are first re-expressed in the current heading
    frame by :func:`tilt_in_heading`, so the thrust axis points where the setpoint says while the
    heading is still turning)

    and mapped to body rates with the ZYX kinematics (the inverse of the Euler-rate equation)::

        p = roll_dot - sin(pitch) yaw_dot
        q = cos(roll) pitch_dot + sin(roll) cos(pitch) yaw_dot
        r = -sin(roll) pitch_dot + cos(roll) cos(pitch) yaw_dot

    Why keep the conversion: the paper feeds angle-loop outputs straight to the rate loop, which
    is right only near level; tilted, a yaw command would then also roll/pitch the vehicle.
    Limits: simple, and fine for the small-to-moderate tilts of a position-holding quadcopter;
    large simultaneous roll+pitch errors follow a curved path and near pitch +-90 deg the
    Euler decomposition itself degenerates. Use :class:`QuaternionAttitudeControl` for
    aggressive manoeuvres.
    """

    ID: ClassVar[int] = 0
    NAME: ClassVar[str] = "euler"
    PARAMS: ClassVar[tuple[Param, ...]] = _ANGLE_GAINS
    __slots__ = ("_kp_roll", "_kp_pitch", "_kp_yaw", "_max_rp", "_max_yaw", "_yaw_acc")

    def __init__(self) -> None:
        self._kp_roll, self._kp_pitch, self._kp_yaw = _DEFAULT_KP
        self._max_rp = _DEFAULT_RP_MAX
        self._max_yaw = _DEFAULT_YAW_MAX
        self._yaw_acc = 0.0

    def configure(self, params: ParamGetter) -> None:
        self.set_gains(params("MC_ROLL_P"), params("MC_PITCH_P"), params("MC_YAW_P"))

    def set_gains(self, kp_roll: float, kp_pitch: float, kp_yaw: float) -> None:
        self._kp_roll = float(kp_roll)
        self._kp_pitch = float(kp_pitch)
        self._kp_yaw = float(kp_yaw)

    def set_rate_limits(self, max_roll_pitch_rad_s: float, max_yaw_rad_s: float) -> None:
        self._max_rp = _mag(max_roll_pitch_rad_s)
        self._max_yaw = _mag(max_yaw_rad_s)

    def set_yaw_brake(self, acc_rad_s2: float) -> None:
        """Yaw deceleration the heading loop plans with (rad/s^2; 0 = off): see :func:`_brake`."""
        a = abs(float(acc_rad_s2))
        self._yaw_acc = a if a < _INF_F else 0.0

    def update(self, q: Quat, roll_sp: float, pitch_sp: float, yaw_sp: float,
               yaw_rate_sp: float) -> Vec3:
        w, x, y, z = q
        # euler_from_q, inlined (it is quadratic in q, hence antipodal-safe)
        roll = _atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        s = 2.0 * (w * y - z * x)
        pitch = _asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        if roll_sp != roll_sp:
            roll_sp = 0.0
        if pitch_sp != pitch_sp:
            pitch_sp = 0.0
        yaw_dot = 0.0 if yaw_rate_sp != yaw_rate_sp else yaw_rate_sp
        if yaw_sp == yaw_sp:
            yaw = _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            d_yaw = wrap_pi(yaw_sp - yaw)
            yaw_dot += _brake(self._kp_yaw * d_yaw, d_yaw, self._yaw_acc) if self._yaw_acc > 0.0 \
                else self._kp_yaw * d_yaw
            if d_yaw != 0.0:
                roll_sp, pitch_sp = tilt_in_heading(roll_sp, pitch_sp, d_yaw)
        roll_dot = self._kp_roll * wrap_pi(roll_sp - roll)
        pitch_dot = self._kp_pitch * (pitch_sp - pitch)
        sr = _sin(roll)
        cr = _cos(roll)
        sp = _sin(pitch)
        cp = _cos(pitch)
        p_sp = roll_dot - sp * yaw_dot
        q_sp = cr * pitch_dot + sr * cp * yaw_dot
        r_sp = -sr * pitch_dot + cr * cp * yaw_dot
        lim = self._max_rp
        ylim = self._max_yaw
        # _clamp inlined (three calls less per update on the gyro-rate path)
        out = (lim if p_sp > lim else (-lim if p_sp < -lim else p_sp),
               lim if q_sp > lim else (-lim if q_sp < -lim else q_sp),
               ylim if r_sp > ylim else (-ylim if r_sp < -ylim else r_sp))
        if out[0] + out[1] + out[2] == out[0] + out[1] + out[2]:
            return out
        return (0.0, 0.0, 0.0)  # non-finite attitude: command no rotation


class QuaternionAttitudeControl:
    """PX4's tilt-prioritised quaternion attitude controller (Brescianini, Hehn, D'Andrea 2013).

    1. Desired attitude ``qd`` from the Euler setpoint (yaw = ``yaw_sp``, or the current yaw when
       ``yaw_sp`` is NaN).
    2. Reduced attitude ``qd_red``: the current attitude rotated by the *shortest* rotation that
       takes the current thrust axis (body z in world) onto the desired one. It corrects tilt
       only, so roll/pitch (the fast, high-authority axes) are never delayed by yaw.
    3. The remaining pure-yaw rotation ``q_mix = qd_red^-1 qd`` is scaled down by the yaw weight
       (default 0.4): ``qd = qd_red * yaw_rotation(w * angle)``. With ``yaw_sp`` NaN there is no
       heading target and ``qd = qd_red``.
    4. Error ``qe = q^-1 qd`` made canonical (``w >= 0``): that choice of sign is what makes the
       controller take the short way round and treat ``q`` and ``-q`` alike (no unwinding).
       Rate setpoint = ``2 * imag(qe) * kp``; ``kp_yaw`` is divided by the yaw weight (as PX4),
       so the effective small-error yaw gain is still ``kp_yaw``.
    5. Yaw-rate feed-forward: ``yaw_rate_sp`` about the world z axis, expressed in body axes
       (``R^T e_z * yaw_rate_sp``), added; then per-axis clamping.

    Why the yaw weight: on this airframe yaw authority is about 1.5 rad/s^2 against ~26 rad/s^2
    for roll/pitch; a full-strength yaw correction would saturate the mixer and steal roll/pitch
    authority.
    """

    ID: ClassVar[int] = 1
    NAME: ClassVar[str] = "quat"
    PARAMS: ClassVar[tuple[Param, ...]] = _ANGLE_GAINS + (
        Param("MC_YAW_WEIGHT", 0.4, 0.0, 1.0, unit="", description="Yaw weight in the quaternion law"),
    )
    __slots__ = ("_kp_roll", "_kp_pitch", "_kp_yaw", "_kp_yaw_eff", "_yaw_w", "_max_rp", "_max_yaw", "_yaw_acc",
                 "_c_roll", "_c_pitch", "_c_tilt")

    def __init__(self) -> None:
        self._kp_roll, self._kp_pitch, self._kp_yaw = _DEFAULT_KP
        self._yaw_acc = 0.0
        self._yaw_w = 0.4
        self._kp_yaw_eff = self._kp_yaw / self._yaw_w
        self._max_rp = _DEFAULT_RP_MAX
        self._max_yaw = _DEFAULT_YAW_MAX
        # last tilt setpoint (the float objects: identity implies the same bits, -0.0 included)
        # and its half-angle products; see update()
        self._c_roll: float | None = None
        self._c_pitch: float | None = None
        self._c_tilt = (1.0, 0.0, 0.0, 0.0)

    def configure(self, params: ParamGetter) -> None:
        self.set_gains(params("MC_ROLL_P"), params("MC_PITCH_P"), params("MC_YAW_P"))
        self.set_yaw_weight(params("MC_YAW_WEIGHT"))

    def set_gains(self, kp_roll: float, kp_pitch: float, kp_yaw: float) -> None:
        self._kp_roll = float(kp_roll)
        self._kp_pitch = float(kp_pitch)
        self._kp_yaw = float(kp_yaw)
        self._update_yaw_gain()

    def set_yaw_weight(self, w: float) -> None:
        """Fraction (0..1) of the yaw error corrected at full priority; clamped to [0, 1]."""
        w = float(w)
        self._yaw_w = 0.0 if not w > 0.0 else (1.0 if w > 1.0 else w)
        self._update_yaw_gain()

    def _update_yaw_gain(self) -> None:
        # PX4: compensate the yaw weight's rescaling of the output (only when the weight is usable)
        self._kp_yaw_eff = self._kp_yaw / self._yaw_w if self._yaw_w > 1e-4 else self._kp_yaw

    def set_rate_limits(self, max_roll_pitch_rad_s: float, max_yaw_rad_s: float) -> None:
        self._max_rp = _mag(max_roll_pitch_rad_s)
        self._max_yaw = _mag(max_yaw_rad_s)

    def set_yaw_brake(self, acc_rad_s2: float) -> None:
        """Yaw deceleration the heading loop plans with (rad/s^2; 0 = off): see :func:`_brake`."""
        a = abs(float(acc_rad_s2))
        self._yaw_acc = a if a < _INF_F else 0.0

    @property
    def yaw_weight(self) -> float:
        return self._yaw_w

    def update(self, q: Quat, roll_sp: float, pitch_sp: float, yaw_sp: float,
               yaw_rate_sp: float) -> Vec3:
        w, x, y, z = q
        if roll_sp != roll_sp:
            roll_sp = 0.0
        if pitch_sp != pitch_sp:
            pitch_sp = 0.0
        # products of the attitude's components used by several terms below, formed once
        yy = y * y
        zz = z * z
        xz = x * z
        wy = w * y
        yz = y * z
        wx = w * x
        heading = yaw_sp == yaw_sp
        if not heading:
            yaw_sp = _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (yy + zz))
        # qd = q_from_euler(roll_sp, pitch_sp, yaw_sp), inlined; the products of two factors that
        # several components share are formed once (the same float operations, left to right)
        # The roll/pitch part depends on the setpoint alone, which changes at the position
        # controller's rate (100 Hz), not the gyro's: it is kept for the same float objects.
        if roll_sp is self._c_roll and pitch_sp is self._c_pitch:
            crcp, srsp, srcp, crsp = self._c_tilt
        else:
            h = roll_sp * 0.5
            cr, sr = _cos(h), _sin(h)
            h = pitch_sp * 0.5
            cp, sp = _cos(h), _sin(h)
            crcp = cr * cp
            srsp = sr * sp
            srcp = sr * cp
            crsp = cr * sp
            self._c_roll = roll_sp
            self._c_pitch = pitch_sp
            self._c_tilt = (crcp, srsp, srcp, crsp)
        h = yaw_sp * 0.5
        cy, sy = _cos(h), _sin(h)
        dw = crcp * cy + srsp * sy
        dx = srcp * cy - crsp * sy
        dy = crsp * cy + srcp * sy
        dz = crcp * sy - srsp * cy

        # thrust axes in world: e_z = R(q) (0,0,1), e_zd = R(qd) (0,0,1)
        ex = 2.0 * (xz + wy)
        ey = 2.0 * (yz - wx)
        ez = w * w - x * x - yy + zz
        fx = 2.0 * (dx * dz + dw * dy)
        fy = 2.0 * (dy * dz - dw * dx)
        fz = dw * dw - dx * dx - dy * dy + dz * dz

        # shortest rotation e_z -> e_zd (matrix::Quaternion(src, dst)), then qd_red = q_rot * q
        cx_ = ey * fz - ez * fy
        cy_ = ez * fx - ex * fz
        cz_ = ex * fy - ey * fx
        dot = ex * fx + ey * fy + ez * fz
        n2_src = ex * ex + ey * ey + ez * ez
        n2_dst = fx * fx + fy * fy + fz * fz
        if dot < 0.0 and cx_ * cx_ + cy_ * cy_ + cz_ * cz_ < 1e-10:  # cheap test first: rarely true
            # thrust axes exactly opposite: any perpendicular axis will do (PX4's corner case)
            ax_, ay_, az_ = abs(ex), abs(ey), abs(ez)
            if ax_ < ay_:
                px, py, pz = (1.0, 0.0, 0.0) if ax_ < az_ else (0.0, 0.0, 1.0)
            else:
                px, py, pz = (0.0, 1.0, 0.0) if ay_ < az_ else (0.0, 0.0, 1.0)
            rw = 0.0
            rx = ey * pz - ez * py
            ry = ez * px - ex * pz
            rz = ex * py - ey * px
        else:
            rw = dot + _sqrt(n2_src * n2_dst)
            rx, ry, rz = cx_, cy_, cz_
        n = _sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
        if n > 0.0:
            inv = 1.0 / n
            rw *= inv
            rx *= inv
            ry *= inv
            rz *= inv
        else:
            rw, rx, ry, rz = 1.0, 0.0, 0.0, 0.0
        if rx > _NEAR_ONE or rx < -_NEAR_ONE or ry > _NEAR_ONE or ry < -_NEAR_ONE:  # abs() > _NEAR_ONE
            # 180 deg tilt correction: full attitude control (PX4 does the same)
            tw, tx, ty, tz = dw, dx, dy, dz
        else:
            tw = rw * w - rx * x - ry * y - rz * z
            tx = rw * x + rx * w + ry * z - rz * y
            ty = rw * y - rx * z + ry * w + rz * x
            tz = rw * z + rx * y - ry * x + rz * w

        if heading:
            # q_mix = qd_red^-1 * qd (a rotation about z), canonical, scaled by the yaw weight
            mw = tw * dw + tx * dx + ty * dy + tz * dz
            mz = tw * dz - tx * dy + ty * dx - tz * dw
            if mw < 0.0:
                mw, mz = -mw, -mz
            mw = 1.0 if mw > 1.0 else (-1.0 if mw < -1.0 else mw)
            mz = 1.0 if mz > 1.0 else (-1.0 if mz < -1.0 else mz)
            yaw_err = 2.0 * _asin(mz)  # the heading still to turn (before the weight)
            yw = self._yaw_w
            aw = _cos(yw * _acos(mw))
            az = _sin(yw * _asin(mz))
            # qd = qd_red * (aw, 0, 0, az)
            gw = tw * aw - tz * az
            gx = tx * aw + ty * az
            gy = ty * aw - tx * az
            gz = tz * aw + tw * az
        else:
            gw, gx, gy, gz = tw, tx, ty, tz

        # qe = q^-1 * qd, canonical
        qw_ = w * gw + x * gx + y * gy + z * gz
        qx_ = w * gx - x * gw - y * gz + z * gy
        qy_ = w * gy + x * gz - y * gw - z * gx
        qz_ = w * gz - x * gy + y * gx - z * gw
        if qw_ < 0.0:
            qx_, qy_, qz_ = -qx_, -qy_, -qz_
        p_sp = 2.0 * qx_ * self._kp_roll
        q_sp = 2.0 * qy_ * self._kp_pitch
        r_sp = 2.0 * qz_ * (self._kp_yaw_eff if heading else 0.0)
        if heading and self._yaw_acc > 0.0:
            r_sp = _brake(r_sp, yaw_err, self._yaw_acc)

        if yaw_rate_sp == yaw_rate_sp:
            # world z in body axes = R^T (0, 0, 1) = third row of R(q)
            p_sp += 2.0 * (xz - wy) * yaw_rate_sp
            q_sp += 2.0 * (yz + wx) * yaw_rate_sp
            r_sp += ez * yaw_rate_sp

        lim = self._max_rp
        ylim = self._max_yaw
        # _clamp inlined (three calls less per update on the gyro-rate path)
        p_sp = lim if p_sp > lim else (-lim if p_sp < -lim else p_sp)
        q_sp = lim if q_sp > lim else (-lim if q_sp < -lim else q_sp)
        r_sp = ylim if r_sp > ylim else (-ylim if r_sp < -ylim else r_sp)
        s = p_sp + q_sp + r_sp
        if s == s:
            return (p_sp, q_sp, r_sp)
        return (0.0, 0.0, 0.0)  # non-finite attitude: command no rotation


#: Attitude strategies by their stable id (the value of ``MC_ATT_CTRL``).
ATTITUDE_CONTROLLERS: dict[int, type[EulerAttitudeControl] | type[QuaternionAttitudeControl]] = make_registry(
    EulerAttitudeControl, QuaternionAttitudeControl)
