"""Position estimator: IMU-driven Kalman filter aided by GPS (position, velocity, altitude) and the
barometer, with GPS delay compensation, innovation gating and resets. Plain floats.

Why this shape: the controllers need a position at the inner-loop rate, but GPS arrives at
5-10 Hz and ~0.12 s late, and the barometer is noisy. The accelerometer (rotated to NED with the
AHRS attitude, gravity removed) carries the estimate between fixes; GPS and baro pull it back.
Three decoupled per-axis filters keep the per-sample cost to a few dozen float operations (the
full 9-15 state EKF of PX4 couples attitude too, which the AHRS already owns here).

This file is the measurement side: :class:`PositionKF` fuses GPS and baro on top of its base class
:class:`~mavfc.lib.position_kf_state.PositionKfState` (:mod:`mavfc.lib.position_kf_state`: the
states, the tuning, the IMU-rate prediction and its equations, the history of past states,
validity and the outputs), and the :class:`PositionEstimator` protocol and registry are here.

**Origin.** Horizontally the caller's frame (the module anchors it at the first good fix).
Vertically: if the baro comes first, the height where the vehicle boots is 0 *by definition*
(exactly; the first reading's noise belongs to ``c`` alone) and the first fix then sets
``ref_alt = alt + p_z(t_m)``, so the running height does not jump; if GPS comes first, its
altitude is the datum and the baro's ``c`` is set from its first reading.

**Measurements** (scalar, sequential): GPS position ``z = p(t_m)``, GPS velocity ``z = v(t_m)``,
GPS altitude ``z = -(alt - ref_alt) - o = p_z(t_m)`` (``o``: a GPS-height re-reference, normally 0),
barometer ``z = -alt_baro = p_z(t_b) + c``.

**Delay compensation (delayed horizon, simplest form).** A GPS fix stamped on arrival at ``t``
was measured at ``t_m = t - EKF_GPS_DELAY``. The innovation uses the state *at* ``t_m``, from
the filter's history of its own corrected states (kept by the base class)::

    y = z - H x(t_m)                       (x(t_m) from the history)

The correction that a filter running at ``t_m`` would make, ``dx_m = K_m y``, propagated forward
to now is ``dx = Phi(T) dx_m`` with ``T = t - t_m`` and ``Phi(T) = F`` over ``T``. Since
``P_now ~ Phi P_m Phi^T``, that is exactly a standard update of the *current* state with the
effective row ``H_eff = H Phi(-T)``::

    position: H_eff = [1, -T, -T^2/2 (, 0)]      velocity: H_eff = [0, 1, T (, 0)]
    S = H_eff P H_eff^T + R,   K = P H_eff^T / S,   x <- x + K y,   P <- P - S K K^T

and every history entry at ``t_k`` is shifted by ``Phi(t_k - t) dx`` so the next fix (0.1 s
later) is compared with corrected states. Without it the estimate trails a 2 m/s vehicle by
``0.12 s * 2 m/s = 0.24 m`` (``tests/lib/test_lib_position_estimator.py`` measures both). The
barometer is fused the same way at its sample time (no extra delay).

**Gating.** A measurement is rejected when ``y^2 > EKF_GATE^2 * S`` (horizontal position and
velocity as a pair: both axes or neither, so a half-jumped fix is never fused). Every rejection
is counted.

**Resets.** GPS position rejected for longer than ``EKF_RESET_T`` while fixes keep coming (the
receiver jumped and stays there): the horizontal position and velocity are reset to GPS (the
state and its history are shifted by the innovation, the covariance is re-initialised). Height
is never jumped to GPS (a GPS altitude glitch must not fly the vehicle into the ground): a GPS
altitude rejected that long while the baro agrees is *re-referenced* (``o += y``); a baro
rejected that long (a baro step) is re-referenced (``c += y``) while GPS altitude agrees, and
only when no other height aid is being accepted is the height state reset to the baro.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

from mavfc.lib.position_kf_cov import _P_MIN, _Cov
from mavfc.lib.position_kf_state import PositionKfConfig, PositionKfState, Vec3

_isfinite = math.isfinite
_VZ_NOISE_FACTOR = 1.5  # GPS vertical velocity is worse than horizontal (PX4 EKF2 uses 1.5 as well)
_INIT_ACC_BIAS_SIGMA = 0.3  # m/s^2: about 1.7 deg of tilt error, or a poorly calibrated accelerometer
_INIT_VEL_SIGMA = 0.1  # m/s: vertical velocity at a baro start (a vehicle boots at rest; GPS soon refines it)


@runtime_checkable
class PositionEstimator(Protocol):
    """What the module needs from a strategy of :data:`POSITION_ESTIMATORS`."""

    def configure(self, cfg: PositionKfConfig) -> None: ...
    def predict(self, t_us: int, accel_ned: Vec3) -> None: ...
    def fuse_gps(self, t_us: int, north_m: float, east_m: float, alt_amsl_m: float, vel_ned: Vec3) -> None: ...
    def fuse_baro(self, t_us: int, alt_amsl_m: float) -> None: ...
    @property
    def position(self) -> Vec3: ...
    @property
    def velocity(self) -> Vec3: ...
    @property
    def acceleration(self) -> Vec3: ...
    @property
    def acceleration_ahrs(self) -> Vec3: ...
    @property
    def xy_valid(self) -> bool: ...
    @property
    def z_valid(self) -> bool: ...
    @property
    def ref_alt_amsl_m(self) -> float: ...
    @property
    def initialised(self) -> bool: ...


class PositionKF(PositionKfState):
    """Per-axis Kalman filter with delayed-measurement fusion; see the module docstrings (this
    one and :mod:`mavfc.lib.position_kf_state`).

    Times are integer microseconds on the autopilot clock (``timestamp_sample_us``). Call
    :meth:`predict` for every IMU sample, then :meth:`fuse_baro` / :meth:`fuse_gps` for any new
    sample (stamped at or before the last prediction).
    """

    # ------------------------------------------------------------------ GPS
    def fuse_gps(self, t_us: int, north_m: float, east_m: float, alt_amsl_m: float, vel_ned: Vec3) -> None:
        """One GPS fix, stamped on arrival at ``t_us``; position in the local frame (north, east)
        and altitude AMSL. The first fix starts the horizontal filter (and fixes the origin's
        altitude so the running height estimate is unchanged)."""
        if self._t_us < 0:
            return  # nothing predicted yet: no time base
        vn, ve, vd = vel_ned
        if not _isfinite(north_m + east_m + vn + ve + vd):
            self.bad_inputs += 1
            return
        alt_ok = _isfinite(alt_amsl_m)
        cfg = self.cfg
        now = self._t_us
        t_m = self._meas_time(t_us, self._delay_us)
        T = (now - t_m) * 1e-6
        xm = self._state_at(t_m)
        rp = cfg.gps_pos_noise_m ** 2
        rv = cfg.gps_vel_noise_m_s ** 2
        v_started = False
        if not self._gps_ref_set and alt_ok:
            self._gps_ref_set = True
            if self._v_init:
                self._ref_alt = alt_amsl_m + xm[4]  # origin altitude consistent with the height estimate
            else:
                self._ref_alt = alt_amsl_m
                self._start_vertical(t_m, 0.0, vd, cfg.gps_alt_noise_m ** 2, (_VZ_NOISE_FACTOR ** 2) * rv)
                self._v_aid_us = self._gps_alt_ok_us = self._gps_alt_seen_us = now
                v_started = True
        if not self._h_init:
            self._start_horizontal(north_m, east_m, vn, ve, t_m, rp, rv)
        else:
            self._fuse_gps_horizontal(north_m, east_m, vn, ve, t_m, T, xm, rp, rv)
        if self._v_init and self._gps_ref_set and not v_started:
            self._fuse_gps_vertical(alt_amsl_m if alt_ok else math.nan, vd, t_m, T, self._state_at(t_m), rv)

    def _start_horizontal(self, north: float, east: float, vn: float, ve: float, t_m: int,
                          rp: float, rv: float) -> None:
        now = self._t_us
        T = (now - t_m) * 1e-6
        self._x[0][:] = [north + vn * T, vn, 0.0]
        self._x[1][:] = [east + ve * T, ve, 0.0]
        self._ph = _Cov(3, (rp, rv, _INIT_ACC_BIAS_SIGMA ** 2))
        for tk, e in zip(self._hist_t, self._hist_x):
            d = (tk - t_m) * 1e-6
            e[0], e[1], e[2], e[3] = north + vn * d, vn, east + ve * d, ve
        self._h_init = True
        self._h_aid_us = self._gps_pos_ok_us = now

    def _start_vertical(self, t_m: int, pd: float, vd: float, rp: float, rv: float) -> None:
        """Height ``pd`` and climb ``vd`` at ``t_m``: the state now and the history follow them."""
        s = self._x[2]
        s[0], s[1], s[2] = pd + vd * (self._t_us - t_m) * 1e-6, vd, 0.0
        self._pv = _Cov(4, (rp, rv, _INIT_ACC_BIAS_SIGMA ** 2, 1.0))
        for tk, e in zip(self._hist_t, self._hist_x):
            e[4], e[5] = pd + vd * (tk - t_m) * 1e-6, vd
        self._v_init = True

    def _apply(self, axis: int, ph: list[float], s: float, y: float, acc: list[float]) -> None:
        """State correction ``K y`` for one axis (the covariance is updated by the caller, once per
        shared covariance), accumulated into ``acc`` for the history patch."""
        st = self._x[axis]
        k = y / s
        for i in range(len(st)):
            d = ph[i] * k
            st[i] += d
            acc[i] += d

    def _fuse_gps_horizontal(self, north: float, east: float, vn: float, ve: float, t_m: int, T: float,
                             xm: list[float], rp: float, rv: float) -> None:
        now = self._t_us
        cov = self._ph
        g2 = self._gate2
        dxn = [0.0, 0.0, 0.0]
        dxe = [0.0, 0.0, 0.0]
        # position
        hp = (1.0, -T, -0.5 * T * T)
        yn, ye = north - xm[0], east - xm[2]
        ph, s = cov.innovation_var(hp, rp)
        if yn * yn > g2 * s or ye * ye > g2 * s:
            self.gps_pos_rejects += 1
            if now - self._gps_pos_ok_us > self._reset_us:
                self._reset_horizontal(yn, ye, vn - xm[1], ve - xm[3], rp, rv)
                return
        else:
            self._apply(0, ph, s, yn, dxn)
            self._apply(1, ph, s, ye, dxe)
            cov.update(ph, s)
            self._gps_pos_ok_us = self._h_aid_us = now
            # the delayed state moves by Phi(-T) dx
            xm[0] += dxn[0] - T * dxn[1] - 0.5 * T * T * dxn[2]
            xm[1] += dxn[1] + T * dxn[2]
            xm[2] += dxe[0] - T * dxe[1] - 0.5 * T * T * dxe[2]
            xm[3] += dxe[1] + T * dxe[2]
        # velocity
        hv = (0.0, 1.0, T)
        yn, ye = vn - xm[1], ve - xm[3]
        ph, s = cov.innovation_var(hv, rv)
        if yn * yn > g2 * s or ye * ye > g2 * s:
            self.gps_vel_rejects += 1
        else:
            self._apply(0, ph, s, yn, dxn)
            self._apply(1, ph, s, ye, dxe)
            cov.update(ph, s)
        self._patch(0, dxn, t_m)
        self._patch(1, dxe, t_m)

    def _reset_horizontal(self, yn: float, ye: float, yvn: float, yve: float, rp: float, rv: float) -> None:
        self._shift(0, yn, yvn)
        self._shift(1, ye, yve)
        self._ph.reset_state(0, rp)
        self._ph.reset_state(1, rv)
        self.xy_resets += 1
        self._gps_pos_ok_us = self._h_aid_us = self._t_us

    def _fuse_gps_vertical(self, alt: float, vd: float, t_m: int, T: float, xm: list[float], rv: float) -> None:
        now = self._t_us
        cov = self._pv
        cfg = self.cfg
        dx = [0.0, 0.0, 0.0, 0.0]
        if _isfinite(alt):
            self._gps_alt_seen_us = now
            z = -(alt - self._ref_alt) - self._gps_z_off
            hp = (1.0, -T, -0.5 * T * T, 0.0)
            y = z - xm[4]
            ph, s = cov.innovation_var(hp, cfg.gps_alt_noise_m ** 2)
            if y * y > self._gate2 * s:
                self.gps_alt_rejects += 1
                if now - self._gps_alt_ok_us > self._reset_us:
                    if now - self._baro_ok_us <= self._reset_us:  # the baro agrees with us: GPS height moved
                        self._gps_z_off += y
                        self.gps_alt_rerefs += 1
                    else:  # nothing else holds the height: take the GPS
                        self._shift(2, y, 0.0)
                        cov.reset_state(0, cfg.gps_alt_noise_m ** 2)
                        self.z_resets += 1
                    self._gps_alt_ok_us = self._v_aid_us = now
            else:
                self._apply(2, ph, s, y, dx)
                cov.update(ph, s)
                self._gps_alt_ok_us = self._v_aid_us = now
                xm[4] += dx[0] - T * dx[1] - 0.5 * T * T * dx[2]
                xm[5] += dx[1] + T * dx[2]
        hv = (0.0, 1.0, T, 0.0)
        y = vd - xm[5]
        ph, s = cov.innovation_var(hv, (_VZ_NOISE_FACTOR ** 2) * rv)
        if y * y > self._gate2 * s:
            self.gps_vel_rejects += 1
        else:
            self._apply(2, ph, s, y, dx)
            cov.update(ph, s)
        self._patch(2, dx, t_m)

    # ------------------------------------------------------------------ barometer
    def fuse_baro(self, t_us: int, alt_amsl_m: float) -> None:
        """One barometer altitude (AMSL from pressure), sampled at ``t_us``."""
        if self._t_us < 0:
            return
        if not _isfinite(alt_amsl_m):
            self.bad_inputs += 1
            return
        cfg = self.cfg
        now = self._t_us
        r = cfg.baro_noise_m ** 2
        zb = -alt_amsl_m
        if not self._v_init:
            # The height origin is where the vehicle is now: that height is exactly 0 by definition
            # and the reading's noise belongs to the offset c alone. (Sharing it moved the height of
            # a vehicle sitting on the ground by ~0.1 m in the first 0.3 s.)
            self._start_vertical(now, 0.0, 0.0, _P_MIN, _INIT_VEL_SIGMA ** 2)
            self._x[2][3] = zb
            self._pv.P[3][3] = r
            self._baro_init = True
            self._baro_ok_us = self._v_aid_us = now
            return
        t_b = self._meas_time(t_us, 0)
        T = (now - t_b) * 1e-6
        xm = self._state_at(t_b)
        cov = self._pv
        if not self._baro_init:  # height already known from GPS: this reading defines the offset
            self._x[2][3] = zb - xm[4]
            cov.reset_state(3, r)
            self._baro_init = True
            self._baro_ok_us = now
            return
        s_ = self._x[2]
        y = zb - (xm[4] + s_[3])
        hv = (1.0, -T, -0.5 * T * T, 1.0)
        ph, s = cov.innovation_var(hv, r)
        if y * y > self._gate2 * s:
            self.baro_rejects += 1
            if now - self._baro_ok_us > self._reset_us:
                gps_alive = now - self._gps_alt_seen_us <= self._reset_us
                if gps_alive and now - self._gps_alt_ok_us <= self._reset_us:  # GPS height agrees: baro moved
                    s_[3] += y
                    cov.reset_state(3, r)
                    self.baro_rerefs += 1
                else:  # nothing else holds the height: take the baro
                    self._shift(2, y, 0.0)
                    cov.reset_state(0, r)
                    self.z_resets += 1
                self._baro_ok_us = self._v_aid_us = now
            return
        dx = [0.0, 0.0, 0.0, 0.0]
        self._apply(2, ph, s, y, dx)
        cov.update(ph, s)
        self._baro_ok_us = self._v_aid_us = now
        self._patch(2, dx, t_b)


POSITION_ESTIMATORS: dict[str, type[PositionKF]] = {"kf": PositionKF}
"""Strategy registry (``EKF_ALGO`` picks by index). Add an entry to add a strategy."""
