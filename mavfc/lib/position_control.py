"""Position controllers: NED position/velocity + setpoints in, tilt + collective thrust out.

Two strategies behind one interface, selected by name through :data:`POSITION_CONTROLLERS`::

    update(pos, vel, pos_sp, vel_sp, yaw, dt, thrust_saturation=0, acc=None)
        -> (roll_sp_rad, pitch_sp_rad, thrust_norm)

* ``pos``, ``vel``: NED position (m) and velocity (m/s) estimates.
* ``pos_sp[i]`` finite: axis i is position-controlled; a finite ``vel_sp[i]`` is then a velocity
  feed-forward. ``pos_sp[i]`` NaN: axis i is velocity-controlled to ``vel_sp[i]``; if that is NaN
  too, to zero velocity (PX4's NaN-means-unset convention).
* ``yaw``: the heading the attitude controller will hold (the yaw setpoint, or the current yaw
  when yaw is rate-controlled). The horizontal acceleration is rotated into this heading frame.
* ``thrust_saturation``: the mixer's collective flag, +1 = at the top (no more thrust available),
  -1 = at the bottom. Stops the vertical integrator winding further into the limit.
* ``acc`` (optional): measured NED acceleration for the velocity D term; when None the velocity
  is differentiated between calls (cascade only; the paper's controller does not use it).
* ``thrust_norm``: collective thrust as a fraction [0, 1] of the vehicle's full thrust.

Sign conventions (tested): the body z axis is tilted against the wanted acceleration, so in the
heading frame (x forward, y right):

* accelerate **forward** (+x) -> **negative pitch** (nose down); positive pitch = nose up =
  accelerate backwards;
* accelerate **right** (+y, east at yaw 0) -> **positive roll** (right side down).

Exactly, for a wanted horizontal acceleration of direction ``(d_f, d_r)`` and a tilt angle ``t``
the body z axis in the heading frame is ``(-sin t d_f, -sin t d_r, cos t)``, hence
``roll = asin(sin t d_r)`` and ``pitch = atan2(-sin t d_f, cos t)``; ``cos(roll) cos(pitch) =
cos t``.

Thrust shaping, shared by both strategies (PX4 ``PositionControl``):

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

Why NaN-safe: a non-finite result (NaN position estimate with a finite setpoint, NaN yaw) returns
the previous output and leaves the integrators untouched; so does ``dt <= 0``.

Cost (timeit best-of-5, dev VM): ~2.5 us (paper) and ~2.3 us (cascade) per ``update``; the
position loop runs at 50-250 Hz, so the paper strategy keeps its three Pid objects.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

from mavfc.frames import GRAVITY_M_S2, Vec3
from mavfc.lib.pid import Pid

__all__ = ["CascadePositionControl", "POSITION_CONTROLLERS", "PaperPositionControl",
           "PositionController", "attitude_from_acceleration"]

_G = GRAVITY_M_S2
_INF = math.inf
_isfinite = math.isfinite
_sqrt = math.sqrt
_TILT_HARD_MAX = math.radians(89.0)


@runtime_checkable
class PositionController(Protocol):
    """What the position-control module needs from a strategy."""

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thrust_saturation: int = 0, acc: Vec3 | None = None) -> tuple[float, float, float]: ...

    def set_hover_thrust(self, norm: float) -> None: ...

    def set_tilt_limit(self, rad: float) -> None: ...

    def set_thrust_limits(self, min_norm: float, max_norm: float) -> None: ...

    def reset(self) -> None: ...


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
        cy = math.cos(yaw)
        sy = math.sin(yaw)
        d_f = cy * dn + sy * de
        d_r = -sy * dn + cy * de
        s = sin_t * d_r
        roll = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        pitch = math.atan2(-sin_t * d_f, cos_t)
    else:
        roll = 0.0
        pitch = 0.0 * yaw  # NaN yaw still propagates so the caller's NaN guard sees it
    return roll, pitch, thrust, tan_t, vsat


def _sign(v: float) -> int:
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


class _PositionControlBase:
    """Shared limits and thrust shaping. Not a strategy on its own."""

    __slots__ = ("_hover", "_tilt_max", "_tan_tilt_max", "_thr_min", "_thr_max", "_xy_margin",
                 "_last", "_vsat")

    def __init__(self) -> None:
        self._hover = 0.5
        self._tilt_max = math.radians(45.0)  # PX4 MPC_TILTMAX_AIR
        self._tan_tilt_max = math.tan(self._tilt_max)
        self._thr_min = 0.12  # PX4 MPC_THR_MIN
        self._thr_max = 1.0
        self._xy_margin = 0.3  # PX4 MPC_THR_XY_MARG
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)

    def set_hover_thrust(self, norm: float) -> None:
        """Collective thrust that balances gravity (the feed-forward). Clamped to (0, 1]."""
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


class PaperPositionControl(_PositionControlBase):
    """The paper's structure: a PID per axis straight from position error to tilt / thrust.

    * x, y: PID on the NED position error, output = **tilt (rad) per metre** in the direction of
      the error (the caller converts its gains into these units). D is on measurement through
      the velocity input: ``D = kd * (vel_sp - vel)``, so with a velocity feed-forward it damps
      the velocity *error* and without one it damps the velocity. The tilt vector
      ``(u_n, u_e)`` is limited in magnitude to the tilt limit, then mapped to the acceleration
      ``g tan|u|`` so the produced tilt is exactly ``|u|``.
    * z: PID on the down-position error, output = thrust_norm per metre, **subtracted** from the
      hover thrust (NED z is down: a target below = positive error = less thrust).
    * A velocity-controlled axis (``pos_sp`` NaN) keeps only the damping term on
      ``vel_sp - vel`` (gain kd) plus the held integrator: the paper has no velocity loop.
    * Anti-windup: per-axis output limit = tilt limit (conditional integration), the previous
      step's tilt-limit flags, the integrator limits (``set_integrator_limits``), and on z the
      mixer's ``thrust_saturation`` or the thrust-limit flag of the previous step.

    Default gains are for a generic ~1.5 kg quad with attitude loops much faster than 2 rad/s:
    xy ``(0.25, 0.0, 0.25)`` (the paper uses no x/y integral either) -> about 1.6 rad/s natural
    frequency; z ``(0.2, 0.05, 0.16)`` at hover 0.5 (z gains scale with the hover thrust).
    """

    __slots__ = ("_pid_x", "_pid_y", "_pid_z", "_sat_x", "_sat_y", "_i_lim_xy")

    def __init__(self) -> None:
        super().__init__()
        self._i_lim_xy = self._tilt_max
        self._pid_x = Pid(0.25, 0.0, 0.25, integrator_limit=self._tilt_max, output_limit=self._tilt_max)
        self._pid_y = Pid(0.25, 0.0, 0.25, integrator_limit=self._tilt_max, output_limit=self._tilt_max)
        self._pid_z = Pid(0.2, 0.05, 0.16, integrator_limit=0.3)
        self._sat_x = 0
        self._sat_y = 0

    def set_xy_gains(self, kp: float, ki: float, kd: float) -> None:
        """Units: rad/m, rad/(m s), rad/(m/s)."""
        self._pid_x.set_gains(kp, ki, kd)
        self._pid_y.set_gains(kp, ki, kd)

    def set_z_gains(self, kp: float, ki: float, kd: float) -> None:
        """Units: thrust_norm/m, thrust_norm/(m s), thrust_norm/(m/s)."""
        self._pid_z.set_gains(kp, ki, kd)

    def set_integrator_limits(self, xy_rad: float, z_norm: float) -> None:
        """x/y integrators (rad of tilt, never above the tilt limit) and z integrator (thrust_norm)."""
        self._i_lim_xy = abs(float(xy_rad))
        self._apply_xy_limits()
        self._pid_z.set_limits(z_norm, _INF)

    def set_tilt_limit(self, rad: float) -> None:
        super().set_tilt_limit(rad)
        self._apply_xy_limits()

    def _apply_xy_limits(self) -> None:
        lim = min(self._i_lim_xy, self._tilt_max)
        self._pid_x.set_limits(lim, self._tilt_max)
        self._pid_y.set_limits(lim, self._tilt_max)

    @property
    def integrator(self) -> Vec3:
        """(x tilt rad, y tilt rad, z thrust_norm; z positive = less thrust)."""
        return (self._pid_x.integrator, self._pid_y.integrator, self._pid_z.integrator)

    def reset(self) -> None:
        self._pid_x.reset()
        self._pid_y.reset()
        self._pid_z.reset()
        self._sat_x = self._sat_y = 0
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thrust_saturation: int = 0, acc: Vec3 | None = None) -> tuple[float, float, float]:
        if not 0.0 < dt < _INF or not _isfinite(yaw):
            return self._last
        px, py, pz = pos
        vx, vy, vz = vel
        sx, sy, sz = pos_sp
        fx, fy, fz = vel_sp
        fx = 0.0 if fx != fx else fx
        fy = 0.0 if fy != fy else fy
        fz = 0.0 if fz != fz else fz
        # A non-finite position or velocity is handled inside Pid: it returns its previous output
        # without touching its state (NaN velocity falls back to differentiating the position).
        ux = self._pid_x.update(sx if sx == sx else px, px, dt, self._sat_x, vx - fx)
        uy = self._pid_y.update(sy if sy == sy else py, py, dt, self._sat_y, vy - fy)
        # Pid saturation +1 blocks growth of u_z = less thrust, i.e. thrust at the bottom (-1)
        zsat = -thrust_saturation if thrust_saturation else -self._vsat
        uz = self._pid_z.update(sz if sz == sz else pz, pz, dt, zsat, vz - fz)

        u = _sqrt(ux * ux + uy * uy)
        limited = u > self._tilt_max
        if limited:
            k = self._tilt_max / u
            ux *= k
            uy *= k
            u = self._tilt_max
        if u > 0.0:
            a = _G * math.tan(u) / u  # so that the produced tilt is exactly |u|
            a_n = ux * a
            a_e = uy * a
        else:
            a_n = a_e = 0.0
        roll, pitch, thrust, _, vsat = attitude_from_acceleration(
            a_n, a_e, self._hover - uz, yaw, self._tan_tilt_max, self._thr_min, self._thr_max,
            self._xy_margin)
        if not _isfinite(roll + pitch + thrust):
            return self._last
        self._sat_x = _sign(ux) if limited else 0
        self._sat_y = _sign(uy) if limited else 0
        self._vsat = vsat
        out = (roll, pitch, thrust)
        self._last = out
        return out


class CascadePositionControl(_PositionControlBase):
    """PX4-style cascade: position P -> velocity setpoint -> velocity PID -> acceleration ->
    thrust vector -> tilt + collective thrust.

    * Position P: ``v_sp = kp * (p_sp - p) + v_ff`` per axis (NaN rules in the module docstring).
      Horizontal speed limited to ``max_xy`` giving priority to the position correction over the
      feed-forward (PX4 ``ControlMath::constrainXY``: staying on the path beats keeping speed);
      vertical limited to ``[-max_up, +max_down]`` (NED z down).
    * Velocity PID in acceleration units: ``a = kp_v (v_sp - v) + I - kd_v * a_meas`` (D on the
      measured acceleration ``acc``, or on the differentiated velocity low-passed at
      ``set_velocity_d_cutoff`` Hz, default 5; the first call has no derivative spike).
    * Thrust: hover thrust is the feed-forward for 1 g; upward component
      ``thr_z = hover (1 - a_z / g)``; tilt and collective via :func:`attitude_from_acceleration`.
    * Anti-windup, vertical: the z integrator does not integrate further into a thrust limit
      (own flag or the mixer's ``thrust_saturation``). Horizontal: PX4's tracking anti-windup,
      ``e_xy -= (2 / kp_v) (a_xy_wanted - a_xy_produced)`` when the tilt limit or the thrust
      budget cut the acceleration, so the integrator unwinds instead of growing while
      tilt-limited. Both integrators are also capped at 1 g for sanity.

    Defaults (PX4): MPC_XY_P 0.95, MPC_Z_P 1.0, MPC_XY_VEL_P/I/D_ACC 1.8/0.4/0.2,
    MPC_Z_VEL_P/I/D_ACC 4.0/2.0/0.0, MPC_XY_VEL_MAX 12 m/s, MPC_Z_VEL_MAX_UP 3, _DN 1.5.
    """

    __slots__ = ("_kp_xy", "_kp_z", "_kpv_xy", "_kiv_xy", "_kdv_xy", "_kpv_z", "_kiv_z", "_kdv_z",
                 "_vmax_xy", "_vmax_up", "_vmax_down", "_ix", "_iy", "_iz", "_prev_v", "_acc_f",
                 "_d_cutoff_hz", "_vel_sp_out")

    def __init__(self) -> None:
        super().__init__()
        self._kp_xy = 0.95
        self._kp_z = 1.0
        self._kpv_xy, self._kiv_xy, self._kdv_xy = 1.8, 0.4, 0.2
        self._kpv_z, self._kiv_z, self._kdv_z = 4.0, 2.0, 0.0
        self._vmax_xy = 12.0
        self._vmax_up = 3.0
        self._vmax_down = 1.5
        self._ix = self._iy = self._iz = 0.0
        self._prev_v: Vec3 | None = None
        self._acc_f: Vec3 = (0.0, 0.0, 0.0)
        self._d_cutoff_hz = 5.0
        self._vel_sp_out: Vec3 = (0.0, 0.0, 0.0)

    def set_position_gains(self, kp_xy: float, kp_z: float) -> None:
        self._kp_xy = float(kp_xy)
        self._kp_z = float(kp_z)

    def set_velocity_gains(self, kp_xy: float, ki_xy: float, kd_xy: float,
                           kp_z: float, ki_z: float, kd_z: float) -> None:
        self._kpv_xy, self._kiv_xy, self._kdv_xy = float(kp_xy), float(ki_xy), float(kd_xy)
        self._kpv_z, self._kiv_z, self._kdv_z = float(kp_z), float(ki_z), float(kd_z)

    def set_velocity_limits(self, max_xy_m_s: float, max_up_m_s: float, max_down_m_s: float) -> None:
        self._vmax_xy = abs(float(max_xy_m_s))
        self._vmax_up = abs(float(max_up_m_s))
        self._vmax_down = abs(float(max_down_m_s))

    def set_velocity_d_cutoff(self, hz: float) -> None:
        """Low-pass on the differentiated velocity (used when no ``acc`` is given); 0 = off."""
        hz = float(hz)
        self._d_cutoff_hz = hz if 0.0 < hz < _INF else 0.0

    @property
    def integrator(self) -> Vec3:
        """Velocity-loop integrators (NED, m/s^2)."""
        return (self._ix, self._iy, self._iz)

    @property
    def velocity_setpoint(self) -> Vec3:
        """The limited velocity setpoint of the last update (for logging)."""
        return self._vel_sp_out

    def reset(self) -> None:
        self._ix = self._iy = self._iz = 0.0
        self._prev_v = None
        self._acc_f = (0.0, 0.0, 0.0)
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thrust_saturation: int = 0, acc: Vec3 | None = None,
               acc_sp: Vec3 | None = None) -> tuple[float, float, float]:
        """``acc_sp`` (NED m/s^2, NaN components = none): acceleration feed-forward from a trajectory,
        so the vehicle does not have to lag the carrot to build the error that accelerates it."""
        if not 0.0 < dt < _INF:
            return self._last
        px, py, pz = pos
        vx, vy, vz = vel
        sx, sy, sz = pos_sp
        fx, fy, fz = vel_sp
        fx = 0.0 if fx != fx else fx
        fy = 0.0 if fy != fy else fy
        fz = 0.0 if fz != fz else fz

        # position P -> velocity setpoint
        cx = self._kp_xy * (sx - px) if sx == sx else 0.0
        cy = self._kp_xy * (sy - py) if sy == sy else 0.0
        cz = self._kp_z * (sz - pz) if sz == sz else 0.0
        wx, wy = _constrain_xy(cx, cy, fx, fy, self._vmax_xy)
        wz = cz + fz
        wz = self._vmax_down if wz > self._vmax_down else (-self._vmax_up if wz < -self._vmax_up else wz)

        # measured acceleration for D
        if acc is not None:
            ax, ay, az = acc
        elif self._prev_v is not None:
            pvx, pvy, pvz = self._prev_v
            rx = (vx - pvx) / dt
            ry = (vy - pvy) / dt
            rz = (vz - pvz) / dt
            if self._d_cutoff_hz > 0.0:
                al = 1.0 - math.exp(-2.0 * math.pi * self._d_cutoff_hz * dt)
                fax, fay, faz = self._acc_f
                ax = fax + al * (rx - fax)
                ay = fay + al * (ry - fay)
                az = faz + al * (rz - faz)
            else:
                ax, ay, az = rx, ry, rz
        else:
            ax = ay = az = 0.0

        # velocity PID -> acceleration setpoint
        ex = wx - vx
        ey = wy - vy
        ez = wz - vz
        a_n = self._kpv_xy * ex + self._ix - self._kdv_xy * ax
        a_e = self._kpv_xy * ey + self._iy - self._kdv_xy * ay
        a_d = self._kpv_z * ez + self._iz - self._kdv_z * az
        if acc_sp is not None:
            gx, gy, gz = acc_sp
            a_n += gx if gx == gx else 0.0
            a_e += gy if gy == gy else 0.0
            a_d += gz if gz == gz else 0.0

        hover = self._hover
        roll, pitch, thrust, tan_t, vsat = attitude_from_acceleration(
            a_n, a_e, hover * (1.0 - a_d / _G), yaw, self._tan_tilt_max, self._thr_min, self._thr_max,
            self._xy_margin)
        if not _isfinite(roll + pitch + thrust + ex + ey + ez + ax + ay + az):
            return self._last

        # vertical anti-windup: +1 = no more thrust up = do not integrate "go up" (ez < 0)
        sat = thrust_saturation if thrust_saturation else vsat
        if (sat > 0 and ez < 0.0) or (sat < 0 and ez > 0.0):
            ez = 0.0
        # horizontal tracking anti-windup (PX4): produced horizontal acceleration ~ g tan(tilt)
        a_h2 = a_n * a_n + a_e * a_e
        a_prod = _G * tan_t
        if a_h2 > a_prod * a_prod and self._kpv_xy > 0.0:
            a_h = _sqrt(a_h2)
            k = 1.0 - a_prod / a_h  # fraction of the wanted acceleration that was cut
            arw = 2.0 / self._kpv_xy
            ex -= arw * a_n * k
            ey -= arw * a_e * k
        ix = self._ix + self._kiv_xy * ex * dt
        iy = self._iy + self._kiv_xy * ey * dt
        iz = self._iz + self._kiv_z * ez * dt
        self._ix = _G if ix > _G else (-_G if ix < -_G else ix)
        self._iy = _G if iy > _G else (-_G if iy < -_G else iy)
        self._iz = _G if iz > _G else (-_G if iz < -_G else iz)
        self._prev_v = (vx, vy, vz)
        self._acc_f = (ax, ay, az)
        self._vsat = vsat
        self._vel_sp_out = (wx, wy, wz)
        out = (roll, pitch, thrust)
        self._last = out
        return out


def _constrain_xy(v0x: float, v0y: float, v1x: float, v1y: float, vmax: float) -> tuple[float, float]:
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


#: Position strategies by parameter value.
POSITION_CONTROLLERS: dict[str, type[PaperPositionControl] | type[CascadePositionControl]] = {
    "paper": PaperPositionControl,
    "cascade": CascadePositionControl,
}
