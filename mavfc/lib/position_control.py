"""Horizontal position controllers: NED position/velocity + setpoints and the vertical thrust
demand in, tilt + collective thrust out.

Two strategies behind one interface, selected by their stable id (``MPC_POS_CTRL``) through
:data:`POSITION_CONTROLLERS`; each declares its own gains and reads them in ``configure``
(:mod:`mavfc.lib.strategy`)::

    update(pos, vel, pos_sp, vel_sp, yaw, dt, thr_z, acc=None, acc_sp=None)
        -> (roll_sp_rad, pitch_sp_rad, thrust_norm)

**One vertical loop.** These strategies control x and y only. The vertical axis is controlled by
the altitude strategy (:mod:`mavfc.lib.altitude_control`), whose output ``thr_z`` -- the wanted
upward thrust component -- comes in here and is combined with the horizontal demand into one
thrust vector (PX4 ``PositionControl``): the tilt limit and the vertical priority below are
computed from that very thrust, and the collective returned is the length of that vector (the
position-control module flies :attr:`vertical_thrust` over the *measured* tilt instead; its
docstring says why). A second z loop here would shape the tilt with a thrust nobody flies (the
bug of issue 9).

* ``pos``, ``vel``: NED position (m) and velocity (m/s) estimates (only x, y are used).
* ``pos_sp[i]`` finite: axis i is position-controlled; a finite ``vel_sp[i]`` is then a velocity
  feed-forward. ``pos_sp[i]`` NaN: axis i is velocity-controlled to ``vel_sp[i]``; if that is NaN
  too, to zero velocity (PX4's NaN-means-unset convention).
* ``yaw``: the heading the attitude controller will hold (the yaw setpoint, or the current yaw
  when yaw is rate-controlled). The horizontal acceleration is rotated into this heading frame.
* ``thr_z``: the vertical loop's upward thrust component (normalised, hover thrust = 1 g).
* ``acc`` (optional): measured NED acceleration for the velocity D term; when None the velocity
  is differentiated between calls (cascade only; the paper's controller does not use it).
* ``acc_sp`` (optional): acceleration feed-forward from a trajectory (cascade only).
* ``thrust_norm``: collective thrust as a fraction [0, 1] of the vehicle's full thrust.
* :attr:`vertical_saturation` after a call: +1 when ``thr_z`` had to be cut (thrust at the top or
  the horizontal margin), -1 when raised to the minimum; the vertical loop's anti-windup flag.
  :attr:`vertical_thrust`: the vertical component that survived the limits.

The thrust vector, its signs and its limits, shared by both strategies, are in
:mod:`mavfc.lib.thrust_vector`.

Why NaN-safe: a non-finite result (NaN position estimate with a finite setpoint, NaN yaw) returns
the previous output and leaves the integrators untouched; so does ``dt <= 0``.

The position loop runs at 50-250 Hz, so the paper strategy keeps its two Pid objects; the cost
per call is in ``mavfc bench --only kernels``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Protocol, runtime_checkable

from mavfc.frames import GRAVITY_M_S2, Vec3
from mavfc.lib.pid import Pid
from mavfc.lib.strategy import ParamGetter, Strategy, make_registry
from mavfc.lib.thrust_vector import PositionControlBase, attitude_from_acceleration, constrain_xy, sign
from mavfc.param_decl import Param

__all__ = ["CascadePositionControl", "POSITION_CONTROLLERS", "PaperPositionControl", "PositionController"]

_G = GRAVITY_M_S2
_INF = math.inf
_isfinite = math.isfinite
_sqrt = math.sqrt


@runtime_checkable
class PositionController(Strategy, Protocol):
    """What the position-control module needs from a strategy (besides ``ID``, ``NAME``,
    ``PARAMS`` and ``configure``). The shared limits come through the setters."""

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thr_z: float, acc: Vec3 | None = None,
               acc_sp: Vec3 | None = None) -> tuple[float, float, float]: ...

    @property
    def vertical_thrust(self) -> float:
        """The vertical component of the last thrust vector, after the thrust limits and the
        horizontal margin: what the vertical loop's ``thr_z`` became."""
        ...

    @property
    def vertical_saturation(self) -> int: ...

    def set_hover_thrust(self, norm: float) -> None: ...

    def set_tilt_limit(self, rad: float) -> None: ...

    def set_thrust_limits(self, min_norm: float, max_norm: float) -> None: ...

    def reset(self) -> None: ...


class PaperPositionControl(PositionControlBase):
    """The paper's structure: a PID per horizontal axis straight from position error to tilt.

    * x, y: PID on the NED position error, output = **tilt (rad) per metre** in the direction of
      the error (the caller converts its gains into these units). D is on measurement through
      the velocity input: ``D = kd * (vel_sp - vel)``, so with a velocity feed-forward it damps
      the velocity *error* and without one it damps the velocity. The tilt vector
      ``(u_n, u_e)`` is limited in magnitude to the tilt limit, then mapped to the acceleration
      ``g tan|u|`` so the produced tilt is exactly ``|u|`` (unless the thrust budget cuts it).
    * z is not here: the paper's altitude PID is :class:`mavfc.lib.altitude_control.PaperAltitudeControl`,
      whose ``thr_z`` this class turns into the collective.
    * A velocity-controlled axis (``pos_sp`` NaN) keeps only the damping term on
      ``vel_sp - vel`` (gain kd) plus the held integrator: the paper has no velocity loop.
    * Anti-windup: per-axis output limit = tilt limit (conditional integration), the previous
      step's tilt-limit flags and the integrator limit (``set_integrator_limits``).
    * ``acc`` and ``acc_sp`` are accepted for the common interface and not used: the paper's law
      has neither an acceleration D term nor a feed-forward.

    Default gains are for a generic ~1.5 kg quad with attitude loops much faster than 2 rad/s:
    xy ``(0.25, 0.0, 0.25)`` (the paper uses no x/y integral either) -> about 1.6 rad/s natural
    frequency.
    """

    ID: ClassVar[int] = 0
    NAME: ClassVar[str] = "paper"
    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("PAP_XY_P", 15.0, 0.0, 100.0, unit="deg/m", description="Paper law: x/y position P (tilt per m)"),
        Param("PAP_XY_I", 0.0, 0.0, 100.0, unit="deg/(m s)", description="Paper law: x/y position I"),
        Param("PAP_XY_D", 4.0, 0.0, 100.0, unit="deg/(m/s)", description="Paper law: x/y position D"),
    )
    __slots__ = ("_pid_x", "_pid_y", "_sat_x", "_sat_y", "_i_lim_xy")

    def __init__(self) -> None:
        super().__init__()
        self._i_lim_xy = self._tilt_max
        self._pid_x = Pid(0.25, 0.0, 0.25, integrator_limit=self._tilt_max, output_limit=self._tilt_max)
        self._pid_y = Pid(0.25, 0.0, 0.25, integrator_limit=self._tilt_max, output_limit=self._tilt_max)
        self._sat_x = 0
        self._sat_y = 0

    def configure(self, params: ParamGetter) -> None:
        """The ``PAP_XY_*`` gains, stored in degrees of tilt per metre."""
        rad = math.radians
        self.set_xy_gains(rad(params("PAP_XY_P")), rad(params("PAP_XY_I")), rad(params("PAP_XY_D")))

    def set_xy_gains(self, kp: float, ki: float, kd: float) -> None:
        """Units: rad/m, rad/(m s), rad/(m/s)."""
        self._pid_x.set_gains(kp, ki, kd)
        self._pid_y.set_gains(kp, ki, kd)

    def set_integrator_limits(self, xy_rad: float) -> None:
        """x/y integrators (rad of tilt, never above the tilt limit)."""
        self._i_lim_xy = abs(float(xy_rad))
        self._apply_xy_limits()

    def set_tilt_limit(self, rad: float) -> None:
        super().set_tilt_limit(rad)
        self._apply_xy_limits()

    def _apply_xy_limits(self) -> None:
        lim = min(self._i_lim_xy, self._tilt_max)
        self._pid_x.set_limits(lim, self._tilt_max)
        self._pid_y.set_limits(lim, self._tilt_max)

    @property
    def integrator(self) -> tuple[float, float]:
        """(x tilt rad, y tilt rad)."""
        return (self._pid_x.integrator, self._pid_y.integrator)

    def reset(self) -> None:
        self._pid_x.reset()
        self._pid_y.reset()
        self._sat_x = self._sat_y = 0
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thr_z: float, acc: Vec3 | None = None,
               acc_sp: Vec3 | None = None) -> tuple[float, float, float]:
        if not 0.0 < dt < _INF or not _isfinite(yaw) or not _isfinite(thr_z):
            return self._last
        px, py = pos[0], pos[1]
        vx, vy = vel[0], vel[1]
        sx, sy = pos_sp[0], pos_sp[1]
        fx, fy = vel_sp[0], vel_sp[1]
        fx = 0.0 if fx != fx else fx
        fy = 0.0 if fy != fy else fy
        # A non-finite position or velocity is handled inside Pid: it returns its previous output
        # without touching its state (NaN velocity falls back to differentiating the position).
        ux = self._pid_x.update(sx if sx == sx else px, px, dt, self._sat_x, vx - fx)
        uy = self._pid_y.update(sy if sy == sy else py, py, dt, self._sat_y, vy - fy)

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
        roll, pitch, thrust, tan_t, vsat = attitude_from_acceleration(
            a_n, a_e, thr_z, yaw, self._tan_tilt_max, self._thr_min, self._thr_max, self._xy_margin)
        if not _isfinite(roll + pitch + thrust):
            return self._last
        self._thr_z_out = thrust / _sqrt(1.0 + tan_t * tan_t)
        self._sat_x = sign(ux) if limited else 0
        self._sat_y = sign(uy) if limited else 0
        self._vsat = vsat
        out = (roll, pitch, thrust)
        self._last = out
        return out


class CascadePositionControl(PositionControlBase):
    """PX4-style horizontal cascade: position P -> velocity setpoint -> velocity PID ->
    acceleration -> thrust vector (with the vertical loop's ``thr_z``) -> tilt + collective.

    * Position P: ``v_sp = kp * (p_sp - p) + v_ff`` per axis (NaN rules in the module docstring).
      Horizontal speed limited to ``max_xy`` giving priority to the position correction over the
      feed-forward (PX4 ``ControlMath::constrainXY``: staying on the path beats keeping speed).
    * Velocity PID in acceleration units: ``a = kp_v (v_sp - v) + I - kd_v * a_meas`` (D on the
      measured acceleration ``acc``, or on the differentiated velocity low-passed at
      ``set_velocity_d_cutoff`` Hz, default 5; the first call has no derivative spike), plus the
      horizontal part of ``acc_sp``.
    * Tilt and collective via :func:`attitude_from_acceleration` with the vertical loop's ``thr_z``.
    * Anti-windup: PX4's tracking anti-windup, ``e_xy -= (2 / kp_v) (a_xy_wanted - a_xy_produced)``
      when the tilt limit or the thrust budget cut the acceleration, so the integrator unwinds
      instead of growing while tilt-limited. The integrators are also capped at 1 g for sanity.

    Defaults (PX4): MPC_XY_P 0.95, MPC_XY_VEL_P/I/D_ACC 1.8/0.4/0.2, MPC_XY_VEL_MAX 12 m/s.
    """

    ID: ClassVar[int] = 1
    NAME: ClassVar[str] = "cascade"
    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("MPC_XY_P", 2.0, 0.0, 10.0, unit="1/s", description="Cascade: position P (vel sp per m)"),
        Param("MPC_XY_VEL_P", 5.0, 0.0, 20.0, unit="1/s", description="Cascade: velocity P (accel per m/s)"),
        Param("MPC_XY_VEL_I", 0.6, 0.0, 20.0, unit="1/s^2", description="Cascade: velocity I"),
        Param("MPC_XY_VEL_D", 0.15, 0.0, 5.0, unit="", description="Cascade: velocity D"),
        Param("MPC_XY_VEL_MAX", 12.0, 0.1, 20.0, unit="m/s", description="Maximum horizontal speed (all "
              "velocity-controlled modes)"),
    )
    __slots__ = ("_kp_xy", "_kpv_xy", "_kiv_xy", "_kdv_xy", "_vmax_xy", "_ix", "_iy", "_prev_v",
                 "_acc_f", "_d_cutoff_hz", "_vel_sp_out", "_alpha_dt", "_alpha")

    def __init__(self) -> None:
        super().__init__()
        self._kp_xy = 0.95
        self._kpv_xy, self._kiv_xy, self._kdv_xy = 1.8, 0.4, 0.2
        self._vmax_xy = 12.0
        self._ix = self._iy = 0.0
        self._prev_v: tuple[float, float] | None = None
        self._acc_f: tuple[float, float] = (0.0, 0.0)
        self._d_cutoff_hz = 5.0
        self._vel_sp_out: tuple[float, float] = (0.0, 0.0)
        self._alpha_dt = math.nan  # the D low-pass gain for this dt (the loop's period, as a rule) ...
        self._alpha = 0.0  # ... at the cutoff then: an exp() per call saved

    def configure(self, params: ParamGetter) -> None:
        self.set_position_gains(params("MPC_XY_P"))
        self.set_velocity_gains(params("MPC_XY_VEL_P"), params("MPC_XY_VEL_I"), params("MPC_XY_VEL_D"))
        self.set_velocity_limits(params("MPC_XY_VEL_MAX"))

    def set_position_gains(self, kp_xy: float) -> None:
        self._kp_xy = float(kp_xy)

    def set_velocity_gains(self, kp_xy: float, ki_xy: float, kd_xy: float) -> None:
        self._kpv_xy, self._kiv_xy, self._kdv_xy = float(kp_xy), float(ki_xy), float(kd_xy)

    def set_velocity_limits(self, max_xy_m_s: float) -> None:
        self._vmax_xy = abs(float(max_xy_m_s))

    def set_velocity_d_cutoff(self, hz: float) -> None:
        """Low-pass on the differentiated velocity (used when no ``acc`` is given); 0 = off."""
        hz = float(hz)
        self._d_cutoff_hz = hz if 0.0 < hz < _INF else 0.0
        self._alpha_dt = math.nan  # the cached gain was for the old cutoff

    @property
    def integrator(self) -> tuple[float, float]:
        """Velocity-loop integrators (north, east; m/s^2)."""
        return (self._ix, self._iy)

    @property
    def velocity_setpoint(self) -> tuple[float, float]:
        """The limited horizontal velocity setpoint of the last update (for logging)."""
        return self._vel_sp_out

    def reset(self) -> None:
        self._ix = self._iy = 0.0
        self._prev_v = None
        self._acc_f = (0.0, 0.0)
        self._vsat = 0
        self._last = (0.0, 0.0, self._hover)

    def update(self, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3, yaw: float, dt: float,
               thr_z: float, acc: Vec3 | None = None,
               acc_sp: Vec3 | None = None) -> tuple[float, float, float]:
        """``acc_sp`` (NED m/s^2, NaN components = none): acceleration feed-forward from a trajectory,
        so the vehicle does not have to lag the carrot to build the error that accelerates it."""
        if not 0.0 < dt < _INF:
            return self._last
        px, py = pos[0], pos[1]
        vx, vy = vel[0], vel[1]
        sx, sy = pos_sp[0], pos_sp[1]
        fx, fy = vel_sp[0], vel_sp[1]
        fx = 0.0 if fx != fx else fx
        fy = 0.0 if fy != fy else fy

        # position P -> velocity setpoint
        cx = self._kp_xy * (sx - px) if sx == sx else 0.0
        cy = self._kp_xy * (sy - py) if sy == sy else 0.0
        wx, wy = constrain_xy(cx, cy, fx, fy, self._vmax_xy)

        # measured acceleration for D
        if acc is not None:
            ax, ay = acc[0], acc[1]
        elif self._prev_v is not None:
            pvx, pvy = self._prev_v
            rx = (vx - pvx) / dt
            ry = (vy - pvy) / dt
            if self._d_cutoff_hz > 0.0:
                if dt != self._alpha_dt:
                    self._alpha = 1.0 - math.exp(-2.0 * math.pi * self._d_cutoff_hz * dt)
                    self._alpha_dt = dt
                al = self._alpha
                fax, fay = self._acc_f
                ax = fax + al * (rx - fax)
                ay = fay + al * (ry - fay)
            else:
                ax, ay = rx, ry
        else:
            ax = ay = 0.0

        # velocity PID -> acceleration setpoint
        ex = wx - vx
        ey = wy - vy
        a_n = self._kpv_xy * ex + self._ix - self._kdv_xy * ax
        a_e = self._kpv_xy * ey + self._iy - self._kdv_xy * ay
        if acc_sp is not None:
            gx, gy = acc_sp[0], acc_sp[1]
            a_n += gx if gx == gx else 0.0
            a_e += gy if gy == gy else 0.0

        roll, pitch, thrust, tan_t, vsat = attitude_from_acceleration(
            a_n, a_e, thr_z, yaw, self._tan_tilt_max, self._thr_min, self._thr_max, self._xy_margin)
        if not _isfinite(roll + pitch + thrust + ex + ey + ax + ay):
            return self._last
        self._thr_z_out = thrust / _sqrt(1.0 + tan_t * tan_t)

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
        self._ix = _G if ix > _G else (-_G if ix < -_G else ix)
        self._iy = _G if iy > _G else (-_G if iy < -_G else iy)
        self._prev_v = (vx, vy)
        self._acc_f = (ax, ay)
        self._vsat = vsat
        self._vel_sp_out = (wx, wy)
        out = (roll, pitch, thrust)
        self._last = out
        return out


#: Position strategies by their stable id (the value of ``MPC_POS_CTRL``).
POSITION_CONTROLLERS: dict[int, type[PaperPositionControl] | type[CascadePositionControl]] = make_registry(
    PaperPositionControl, CascadePositionControl)
