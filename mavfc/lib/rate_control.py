"""Three-axis body-rate PID (PX4 ``lib/rate_control``): rates in, normalised torque out.

Axes are FRD body: roll about +x (right side down), pitch about +y (nose up), yaw about +z (nose
right). Output torque is normalised to ``[-output_limit, +output_limit]`` (default +-1), the unit
the mixer takes.

Per axis::

    e      = rate_sp - rate                 (NaN rate_sp component = hold zero rate on that axis)
    torque = kp e + I - kd * angular_accel   (D on measurement: no kick on setpoint steps)
    I     += i_factor * ki * e * dt          (then clamped to +-integrator_limit)

Choices, after PX4:

* The torque uses the integrator *before* this step's integration (PX4's order), so one call
  costs one pass and the I term lags by one sample, which is immaterial at 250 Hz-1 kHz.
* ``angular_accel`` (optional, already filtered upstream as PX4's ``vehicle_angular_velocity``
  derivative is) is used as-is. Without it the gyro rates are differentiated between calls and
  low-passed at ``d_cutoff_hz`` (0 = unfiltered) with the call's dt. The first call after
  construction / :meth:`reset_integral` has no previous sample and gives D = 0, not a spike.
* Anti-windup: ``saturation[i] == +1`` (the mixer could not deliver more positive torque on axis
  i) blocks positive integration, -1 blocks negative; the same happens when the torque is clamped
  by ``output_limit``. PX4's ``i_factor = max(0, 1 - (e / 400 deg/s)^2)`` fades the I gain out for
  huge errors (flips, tumbles) where integrating only winds up.
* ``landed``: integration is skipped, so the integrators hold (PX4). Resetting them on disarm is
  the module's job (:meth:`reset_integral`).
* Non-finite results never leave: an axis whose torque comes out non-finite (NaN gyro) outputs 0
  and keeps its state; ``dt <= 0`` or non-finite returns the previous torque.

Why unrolled floats rather than three :class:`mavfc.lib.pid.Pid` objects: measured with timeit
(best of 7 x 100k, CPython 3.11, dev VM), this ``update`` costs ~1.2 us per call against ~1.5 us
for three ``Pid.update`` calls plus the NaN handling and tuple packing -- and it does more (PX4's
I-gain fade). 20 % on the 1 kHz inner loop is measurable, so the axes stay unrolled.
``tests/lib/test_lib_rate_control.py::test_cost_per_call`` prints the figure with ``-s``.
"""

from __future__ import annotations

import math
from typing import ClassVar, Protocol, runtime_checkable

from mavfc.frames import Vec3
from mavfc.lib.strategy import ParamGetter, Strategy, make_registry
from mavfc.param_decl import Param, axis_params

__all__ = ["RATE_CONTROLLERS", "RateControl", "RateController"]

_AXES = ("ROLLRATE", "PITCHRATE", "YAWRATE")

_INF = math.inf
_TWO_PI = 2.0 * math.pi
_I_FADE_RATE = math.radians(400.0)  # PX4: the I gain fades to 0 at this rate error
_INV_I_FADE = 1.0 / _I_FADE_RATE
_isfinite = math.isfinite
_exp = math.exp
_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_NO_SAT: tuple[int, int, int] = (0, 0, 0)


def _mag(v: float) -> float:
    v = abs(float(v))
    return _INF if v != v else v


@runtime_checkable
class RateController(Strategy, Protocol):
    """What the rate-control module needs from a strategy (besides ``ID``, ``NAME``, ``PARAMS``
    and ``configure``)."""

    def update(self, rates: Vec3, rates_sp: Vec3, dt: float,
               saturation: tuple[int, int, int] = _NO_SAT, landed: bool = False,
               angular_accel: Vec3 | None = None) -> Vec3: ...

    def reset_integral(self) -> None: ...

    @property
    def integrator(self) -> Vec3: ...


class RateControl:
    """Three-axis rate PID; see the module docstring."""

    ID: ClassVar[int] = 0
    NAME: ClassVar[str] = "pid"
    # Yaw P 1.2 (was 0.6): the yaw rate lagged a decelerating yaw setpoint, so a 180 deg turn
    # overshot by 8 deg in Hold and 7 deg in offboard; at 1.2 it is 4.5 deg and 0.5 deg, and the
    # 20-seed accuracy sweeps moved by at most 0.009 deg/s (README, "Flying like PX4").
    PARAMS: ClassVar[tuple[Param, ...]] = axis_params("MC_", {
        "ROLLRATE": {"P": 0.30, "I": 0.40, "D": 0.004},
        "PITCHRATE": {"P": 0.30, "I": 0.40, "D": 0.004},
        "YAWRATE": {"P": 1.20, "I": 0.30, "D": 0.0},
    }, unit="norm/(rad/s)", what="Body-rate PID", max_=50.0) + (
        Param("MC_RR_INT_LIM", 0.30, 0.0, 1.0, unit="norm", description="Roll/pitch rate integrator limit"),
        Param("MC_YR_INT_LIM", 0.30, 0.0, 1.0, unit="norm", description="Yaw rate integrator limit"),
        Param("MC_RATE_D_CUT", 40.0, 0.0, 500.0, unit="Hz", description="D-term low-pass cutoff (0 = off)"),
        Param("MC_TORQUE_MAX", 1.0, 0.0, 1.0, unit="norm", description="Torque output limit per axis"),
    )
    __slots__ = ("_kpx", "_kpy", "_kpz", "_kix", "_kiy", "_kiz", "_kdx", "_kdy", "_kdz",
                 "_ilx", "_ily", "_ilz", "_out_lim", "_d_cutoff_hz", "_d_w",
                 "_ix", "_iy", "_iz", "_px", "_py", "_pz", "_has_prev",
                 "_dfx", "_dfy", "_dfz", "_last", "_c_dt", "_c_inv_dt", "_c_alpha")

    def __init__(self) -> None:
        self._kpx = self._kpy = self._kpz = 0.0
        self._kix = self._kiy = self._kiz = 0.0
        self._kdx = self._kdy = self._kdz = 0.0
        self._ilx = self._ily = self._ilz = 0.3  # PX4 MC_*R_INT_LIM default
        self._out_lim = 1.0
        self._d_cutoff_hz = 0.0
        self._d_w = 0.0
        self._ix = self._iy = self._iz = 0.0
        self._px = self._py = self._pz = 0.0
        self._has_prev = False
        self._dfx = self._dfy = self._dfz = 0.0
        self._last: Vec3 = _ZERO3
        # 1/dt and the D low-pass factor for the last dt seen: dt is the same every tick at a fixed
        # IMU rate, so the division and the exp() are done once, not per call (same values).
        self._c_dt = math.nan
        self._c_inv_dt = 0.0
        self._c_alpha = 0.0

    # ------------------------------------------------------------------ setters

    def configure(self, params: ParamGetter) -> None:
        r, p, y = _AXES
        self.set_gains((params(f"MC_{r}_P"), params(f"MC_{p}_P"), params(f"MC_{y}_P")),
                       (params(f"MC_{r}_I"), params(f"MC_{p}_I"), params(f"MC_{y}_I")),
                       (params(f"MC_{r}_D"), params(f"MC_{p}_D"), params(f"MC_{y}_D")))
        rr = params("MC_RR_INT_LIM")
        self.set_integrator_limits((rr, rr, params("MC_YR_INT_LIM")))
        self.set_output_limit(params("MC_TORQUE_MAX"))
        self.set_d_cutoff(params("MC_RATE_D_CUT"))

    def set_gains(self, kp: Vec3, ki: Vec3, kd: Vec3) -> None:
        self._kpx, self._kpy, self._kpz = (float(v) for v in kp)
        self._kix, self._kiy, self._kiz = (float(v) for v in ki)
        self._kdx, self._kdy, self._kdz = (float(v) for v in kd)

    def set_integrator_limits(self, limits: Vec3) -> None:
        """Magnitudes (NaN = unlimited); the integrators are clamped at once."""
        self._ilx, self._ily, self._ilz = (_mag(v) for v in limits)
        self._ix = max(-self._ilx, min(self._ilx, self._ix))
        self._iy = max(-self._ily, min(self._ily, self._iy))
        self._iz = max(-self._ilz, min(self._ilz, self._iz))

    def set_output_limit(self, limit: float) -> None:
        self._out_lim = _mag(limit)

    def set_d_cutoff(self, hz: float) -> None:
        """Low-pass on the differentiated gyro (0 = off). Ignored when angular_accel is supplied."""
        hz = float(hz)
        self._d_cutoff_hz = hz if 0.0 < hz < _INF else 0.0
        self._d_w = _TWO_PI * self._d_cutoff_hz
        self._c_dt = math.nan  # the cached low-pass factor belongs to the old cutoff

    # ------------------------------------------------------------------ state

    def reset_integral(self) -> None:
        """Zero the integrators and forget the derivative history (disarm, mode change)."""
        self._ix = self._iy = self._iz = 0.0
        self._has_prev = False
        self._dfx = self._dfy = self._dfz = 0.0

    def set_integrator(self, integrator: Vec3) -> None:
        """Seed the integrators (bumpless hand-over from another controller); clamped."""
        ix, iy, iz = (float(v) if _isfinite(v) else 0.0 for v in integrator)
        self._ix = max(-self._ilx, min(self._ilx, ix))
        self._iy = max(-self._ily, min(self._ily, iy))
        self._iz = max(-self._ilz, min(self._ilz, iz))

    @property
    def integrator(self) -> Vec3:
        return (self._ix, self._iy, self._iz)

    @property
    def last_output(self) -> Vec3:
        return self._last

    # ------------------------------------------------------------------ update

    def update(self, rates: Vec3, rates_sp: Vec3, dt: float,
               saturation: tuple[int, int, int] = _NO_SAT, landed: bool = False,
               angular_accel: Vec3 | None = None) -> Vec3:
        if not 0.0 < dt < _INF:
            return self._last
        rx, ry, rz = rates
        sx, sy, sz = rates_sp
        if sx != sx:
            sx = 0.0
        if sy != sy:
            sy = 0.0
        if sz != sz:
            sz = 0.0
        ex = sx - rx
        ey = sy - ry
        ez = sz - rz

        # angular acceleration for the D term
        if angular_accel is not None:
            ax, ay, az = angular_accel
        elif self._has_prev:
            if dt != self._c_dt:
                self._c_dt = dt
                self._c_inv_dt = 1.0 / dt
                self._c_alpha = 1.0 - _exp(-self._d_w * dt)
            inv_dt = self._c_inv_dt
            ax = (rx - self._px) * inv_dt
            ay = (ry - self._py) * inv_dt
            az = (rz - self._pz) * inv_dt
            if self._d_w > 0.0:
                a = self._c_alpha
                f = self._dfx
                ax = f + a * (ax - f)
                f = self._dfy
                ay = f + a * (ay - f)
                f = self._dfz
                az = f + a * (az - f)
        else:
            ax = ay = az = 0.0

        ix = self._ix
        iy = self._iy
        iz = self._iz
        tx = self._kpx * ex + ix - self._kdx * ax
        ty = self._kpy * ey + iy - self._kdy * ay
        tz = self._kpz * ez + iz - self._kdz * az
        lim = self._out_lim
        nlim = -lim
        # clip flags: +1 / -1 when the torque hits the output limit (conditional integration)
        cx = cy = cz = 0
        if tx > lim:
            tx, cx = lim, 1
        elif tx < nlim:
            tx, cx = nlim, -1
        if ty > lim:
            ty, cy = lim, 1
        elif ty < nlim:
            ty, cy = nlim, -1
        if tz > lim:
            tz, cz = lim, 1
        elif tz < nlim:
            tz, cz = nlim, -1

        if not landed:
            satx, saty, satz = saturation
            # (sat or clip) first: the usual case, nothing saturated, then costs one test per axis
            # x
            if (satx or cx) and ((ex > 0.0 and (satx > 0 or cx > 0)) or (ex < 0.0 and (satx < 0 or cx < 0))):
                pass
            else:
                f = ex * _INV_I_FADE
                f = 1.0 - f * f
                if f > 0.0:
                    ix += f * self._kix * ex * dt
                    ix = self._ilx if ix > self._ilx else (-self._ilx if ix < -self._ilx else ix)
            # y
            if (saty or cy) and ((ey > 0.0 and (saty > 0 or cy > 0)) or (ey < 0.0 and (saty < 0 or cy < 0))):
                pass
            else:
                f = ey * _INV_I_FADE
                f = 1.0 - f * f
                if f > 0.0:
                    iy += f * self._kiy * ey * dt
                    iy = self._ily if iy > self._ily else (-self._ily if iy < -self._ily else iy)
            # z
            if (satz or cz) and ((ez > 0.0 and (satz > 0 or cz > 0)) or (ez < 0.0 and (satz < 0 or cz < 0))):
                pass
            else:
                f = ez * _INV_I_FADE
                f = 1.0 - f * f
                if f > 0.0:
                    iz += f * self._kiz * ez * dt
                    iz = self._ilz if iz > self._ilz else (-self._ilz if iz < -self._ilz else iz)

        if _isfinite(tx + ty + tz + ix + iy + iz):
            self._ix = ix
            self._iy = iy
            self._iz = iz
            self._px = rx
            self._py = ry
            self._pz = rz
            self._dfx = ax
            self._dfy = ay
            self._dfz = az
            self._has_prev = True
        else:
            # slow path: commit only the axes that stayed finite, zero the others
            if _isfinite(tx + ix + ax):
                self._ix, self._px, self._dfx = ix, rx, ax
            else:
                tx = 0.0
            if _isfinite(ty + iy + ay):
                self._iy, self._py, self._dfy = iy, ry, ay
            else:
                ty = 0.0
            if _isfinite(tz + iz + az):
                self._iz, self._pz, self._dfz = iz, rz, az
            else:
                tz = 0.0
        out = (tx, ty, tz)
        self._last = out
        return out


#: Rate strategies by stable id. One law today, so the module has no selector parameter yet; a
#: second law adds ``MC_RATE_CTRL`` (``selector_param``) with this registry.
RATE_CONTROLLERS: dict[int, type[RateControl]] = make_registry(RateControl)
