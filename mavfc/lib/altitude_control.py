"""Altitude control: the one vertical loop. Height error -> wanted upward thrust component.

Two strategies with one interface, chosen by their stable id (the ``MPC_ALT_CTRL`` parameter)
through :data:`ALTITUDE_CONTROLLERS`; each declares its own gains and reads them in ``configure``
(:mod:`mavfc.lib.strategy`)::

    update(z, vz, z_sp, vz_sp, dt, saturation=0) -> thr_z

* :class:`PaperAltitudeControl` - the paper's single PID on height, added to the hover thrust;
* :class:`CascadeAltitudeControl` - PX4-style: height P -> climb-rate setpoint (limited) ->
  climb-rate PI -> vertical acceleration -> thrust around the hover point.

``thr_z`` is the *vertical component* of the thrust (normalised, the hover thrust balances 1 g),
not yet compensated for tilt and not clamped: where it goes depends on the mode.

* With position control the horizontal strategy (:mod:`mavfc.lib.position_control`) combines it
  with the horizontal demand into one thrust vector (PX4 ``PositionControl``): the tilt limit and
  the vertical priority are computed from it, and the collective is that vector's length.
* With altitude control only (ALTCTL, altitude hold in ACRO/offboard) :func:`tilt_compensate`
  divides it by the *measured* tilt cosine, so a banked vehicle keeps its height (at 20 deg of
  bank the vertical component of thrust is 6 % lower), and clamps it to the thrust limits.

Either way there is exactly one vertical controller; its integrator stops in the direction the
``saturation`` flag reports (the mixer's collective flag, or the thrust shaping's own flag).

Frames: NED, so height is ``-z`` and climb rate is ``-vz``. Plain floats (hot loop, no numpy).
"""

from __future__ import annotations

import math
from typing import ClassVar, Protocol, runtime_checkable

from mavfc.lib.strategy import ParamGetter, Strategy, make_registry
from mavfc.param_decl import Param

__all__ = ["ALTITUDE_CONTROLLERS", "AltitudeController", "CascadeAltitudeControl", "PaperAltitudeControl",
           "tilt_compensate"]

G = 9.80665
_isfinite = math.isfinite  # bound once: the loop runs at 50-250 Hz
_COS_MIN = 0.5  # do not compensate beyond 60 deg of tilt: at that point thrust is needed for attitude


def tilt_compensate(thr_z: float, cos_tilt: float, thr_min: float, thr_max: float) -> tuple[float, int]:
    """Collective for a vertical thrust component at the measured tilt, and the saturation flag
    (+1 cut at ``thr_max``, -1 raised to ``thr_min``, else 0) for the vertical loop's anti-windup:
    a demand clamped at the minimum while braking a climb must not wind the integrator down."""
    c = cos_tilt if cos_tilt > _COS_MIN else _COS_MIN
    t = thr_z / c
    if t > thr_max:
        return thr_max, 1
    if t < thr_min:
        return thr_min, -1
    return t, 0


@runtime_checkable
class AltitudeController(Strategy, Protocol):
    """What the position-control module needs from a vertical strategy."""

    def update(self, z: float, vz: float, z_sp: float, vz_sp: float, dt: float,
               saturation: int = 0) -> float: ...

    def set_hover_thrust(self, hover_norm: float) -> None: ...

    def reset(self, integrator: float = 0.0) -> None: ...


class _AltitudeBase:
    __slots__ = ("hover", "integ", "i_limit", "last_output")

    def __init__(self) -> None:
        self.hover = 0.5
        self.integ = 0.0
        self.i_limit = 0.4
        self.last_output = self.hover

    def set_hover_thrust(self, hover_norm: float) -> None:
        self.hover = hover_norm

    def set_integrator_limit(self, limit: float) -> None:
        self.i_limit = limit

    def reset(self, integrator: float = 0.0) -> None:
        self.integ = integrator

    def _integrate(self, rate: float, dt: float, saturation: int) -> None:
        if (saturation > 0 and rate > 0.0) or (saturation < 0 and rate < 0.0):
            return
        x, lim = self.integ + rate * dt, self.i_limit  # clamped to +-lim
        self.integ = -lim if x < -lim else (lim if x > lim else x)


class PaperAltitudeControl(_AltitudeBase):
    """thr_z = hover + Kp e + Ki integral(e) - Kd climb-rate-error, with e = height error (m)."""

    ID: ClassVar[int] = 0
    NAME: ClassVar[str] = "paper"
    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("PAP_Z_P", 1.868, 0.0, 10.0, unit="norm/m", description="Paper law: altitude P (1000 rad/s/m)"),
        Param("PAP_Z_I", 0.00654, 0.0, 10.0, unit="norm/(m s)", description="Paper law: altitude I (3.5)"),
        Param("PAP_Z_D", 0.560, 0.0, 10.0, unit="norm/(m/s)", description="Paper law: altitude D (300)"),
    )
    __slots__ = ("kp", "ki", "kd")

    def __init__(self, kp: float = 1.868, ki: float = 0.00654, kd: float = 0.560) -> None:
        super().__init__()
        self.kp, self.ki, self.kd = kp, ki, kd

    def configure(self, params: ParamGetter) -> None:
        self.set_gains(params("PAP_Z_P"), params("PAP_Z_I"), params("PAP_Z_D"))

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd

    def update(self, z: float, vz: float, z_sp: float, vz_sp: float, dt: float,
               saturation: int = 0) -> float:
        if not (dt > 0.0) or not (_isfinite(z) and _isfinite(vz)):
            return self.last_output
        vz_ff = vz_sp if _isfinite(vz_sp) else 0.0
        e = (z - z_sp) if _isfinite(z_sp) else 0.0  # height error = -(z_sp - z)
        self._integrate(self.ki * e, dt, saturation)
        u = self.kp * e + self.integ + self.kd * (vz - vz_ff)  # D on measured climb rate (-vz)
        out = self.hover + u
        self.last_output = out
        return out


class CascadeAltitudeControl(_AltitudeBase):
    """Height P -> climb-rate setpoint -> climb-rate PI -> acceleration -> thr_z."""

    ID: ClassVar[int] = 1
    NAME: ClassVar[str] = "cascade"
    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("MPC_Z_P", 5.0, 0.0, 10.0, unit="1/s", description="Cascade: height P (climb rate per m)"),
        Param("MPC_Z_VEL_P", 15.0, 0.0, 30.0, unit="1/s", description="Cascade: climb-rate P (accel per m/s)"),
        Param("MPC_Z_VEL_I", 8.0, 0.0, 30.0, unit="1/s^2", description="Cascade: climb-rate I"),
        Param("MPC_Z_VEL_D", 0.0, 0.0, 5.0, unit="", description="Cascade: climb-rate D"),
        Param("MPC_Z_VEL_MAX_UP", 3.0, 0.1, 10.0, unit="m/s", description="Maximum climb rate"),
        Param("MPC_Z_VEL_MAX_DN", 1.5, 0.1, 10.0, unit="m/s", description="Maximum descent rate"),
    )
    __slots__ = ("kp_pos", "kp_vel", "ki_vel", "kd_vel", "v_up", "v_down", "_last_vz")

    def __init__(self) -> None:
        super().__init__()
        self.kp_pos, self.kp_vel, self.ki_vel, self.kd_vel = 1.5, 4.0, 2.0, 0.0
        self.v_up, self.v_down = 3.0, 1.5
        self._last_vz = math.nan

    def configure(self, params: ParamGetter) -> None:
        self.set_gains(params("MPC_Z_P"), params("MPC_Z_VEL_P"), params("MPC_Z_VEL_I"), params("MPC_Z_VEL_D"))
        self.set_velocity_limits(params("MPC_Z_VEL_MAX_UP"), params("MPC_Z_VEL_MAX_DN"))

    def set_gains(self, kp_pos: float, kp_vel: float, ki_vel: float, kd_vel: float = 0.0) -> None:
        self.kp_pos, self.kp_vel, self.ki_vel, self.kd_vel = kp_pos, kp_vel, ki_vel, kd_vel

    def set_velocity_limits(self, up_m_s: float, down_m_s: float) -> None:
        self.v_up, self.v_down = up_m_s, down_m_s

    def update(self, z: float, vz: float, z_sp: float, vz_sp: float, dt: float,
               saturation: int = 0) -> float:
        if not (dt > 0.0) or not (_isfinite(z) and _isfinite(vz)):
            return self.last_output
        vz_ff = vz_sp if _isfinite(vz_sp) else 0.0
        vz_cmd = self.kp_pos * (z_sp - z) + vz_ff if _isfinite(z_sp) else vz_ff
        lo, hi = -self.v_up, self.v_down  # NED: negative = climbing
        limited = vz_cmd < lo or vz_cmd > hi
        vz_cmd = lo if vz_cmd < lo else (hi if vz_cmd > hi else vz_cmd)
        err_up = vz - vz_cmd  # climb-rate error, positive = should climb faster
        accel_meas = 0.0
        if self.kd_vel and self._last_vz == self._last_vz:
            accel_meas = (vz - self._last_vz) / dt
        self._last_vz = vz
        # Integrate in normalised-thrust units so the limit and anti-windup flag share one scale.
        # Not while the climb rate is limited: the velocity error then is the transient of a large
        # step, not a steady disturbance, and integrating it leaves a slow tail after the step.
        if not limited:
            self._integrate(self.ki_vel * err_up * self.hover / G, dt, saturation)
        a_up = self.kp_vel * err_up + self.kd_vel * accel_meas
        out = self.hover * (1.0 + a_up / G) + self.integ
        self.last_output = out
        return out


#: Vertical strategies by their stable id (the value of ``MPC_ALT_CTRL``).
ALTITUDE_CONTROLLERS: dict[int, type[PaperAltitudeControl] | type[CascadeAltitudeControl]] = make_registry(
    PaperAltitudeControl, CascadeAltitudeControl)
