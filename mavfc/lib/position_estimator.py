"""Position estimator: IMU-driven Kalman filter aided by GPS (position, velocity, altitude) and the
barometer, with GPS delay compensation, innovation gating and resets. Plain floats.

Why this shape: the controllers need a position at the inner-loop rate, but GPS arrives at
5-10 Hz and ~0.12 s late, and the barometer is noisy. The accelerometer (rotated to NED with the
AHRS attitude, gravity removed) carries the estimate between fixes; GPS and baro pull it back.
Three decoupled per-axis filters keep the per-sample cost to a few dozen float operations (the
full 9-15 state EKF of PX4 couples attitude too, which the AHRS already owns here).

**States.** Horizontal axes (north, east): ``x = [p, v, b]``: position (m), velocity (m/s) and
accelerometer bias expressed in NED (m/s^2). The bias state also absorbs the horizontal error
that a small tilt error makes (``g * tilt``), which is what really limits a decoupled filter.
Vertical (down): ``x = [p, v, b, c]`` where ``c`` is the barometer offset (its datum plus slow
drift), so the baro measures height *shape* and GPS altitude, weighted low, fixes the offset.

**Prediction** at the IMU rate with ``u`` = kinematic acceleration from the IMU, NED
(``R(q) f + (0, 0, g)``) and ``a = u - b``::

    p <- p + v dt + a dt^2 / 2        F = [[1, dt, -dt^2/2, 0],
    v <- v + a dt                          [0,  1,     -dt, 0],
    b <- b,   c <- c                       [0,  0,       1, 0],
                                           [0,  0,       0, 1]]
    P <- F P F^T + Q,  Q = qa [[dt^3/3, dt^2/2], [dt^2/2, dt]] on (p, v) + qb dt on b + qc dt on c

with ``qa`` the white-acceleration density squared (``EKF_ACC_NOISE`` horizontally, where it
also covers tilt error; ``EKF_ACC_Z_NOISE`` vertically), ``qb`` the bias random walk
(``EKF_ACCH_B_NOISE`` horizontally: there ``b`` tracks ``g * tilt error``, which moves with the
AHRS, so it is fast; ``EKF_ACC_B_NOISE`` vertically: a real sensor bias) and ``qc`` the baro
offset's (``EKF_BARO_B_NOISE``). x and y see the same model and the same measurements, so they
share one covariance (computed once per sample).

**Origin.** Horizontally the caller's frame (the module anchors it at the first good fix).
Vertically: if the baro comes first, the height where the vehicle boots is 0 *by definition*
(exactly; the first reading's noise belongs to ``c`` alone) and the first fix then sets
``ref_alt = alt + p_z(t_m)``, so the running height does not jump; if GPS comes first, its
altitude is the datum and the baro's ``c`` is set from its first reading.

**Measurements** (scalar, sequential): GPS position ``z = p(t_m)``, GPS velocity ``z = v(t_m)``,
GPS altitude ``z = -(alt - ref_alt) - o = p_z(t_m)`` (``o``: a GPS-height re-reference, normally 0),
barometer ``z = -alt_baro = p_z(t_b) + c``.

**Delay compensation (delayed horizon, simplest form).** A GPS fix stamped on arrival at ``t``
was measured at ``t_m = t - EKF_GPS_DELAY``. The filter keeps a short history of its own
(corrected) states at the IMU rate. The innovation uses the state *at* ``t_m``::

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

**Validity.** ``xy_valid`` / ``z_valid`` are false until the first GPS fix / first height
measurement, and again when no aid has been accepted for ``EKF_NOAID_TOUT`` (dead reckoning).

**Outputs.** :attr:`PositionKF.acceleration` is the estimate ``u - b``.
:attr:`PositionKF.acceleration_ahrs` removes only a share ``acc_bias_feed`` of the horizontal
``b``: the AHRS compensating with ``u`` (built from its own attitude) sees ``b`` as its whole
tilt correction, and that share is the gain of the AHRS-estimator loop (see the property).

**Robustness.** Non-finite inputs are ignored (a non-finite accelerometer sample is replaced by
the last good one); a non-finite state (should never happen) resets the filter.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from mavfc.lib.position_kf_cov import _P_MIN, _Cov

Vec3 = tuple[float, float, float]

_isfinite = math.isfinite
_VZ_NOISE_FACTOR = 1.5  # GPS vertical velocity is worse than horizontal (PX4 EKF2 uses 1.5 as well)
_DT_MAX_S = 0.1  # a longer IMU gap is predicted as 0.1 s: better a small position error than a wild one
_HISTORY_MARGIN_US = 150_000  # history kept beyond the GPS delay (GPS jitter, baro, polling)
_INIT_ACC_BIAS_SIGMA = 0.3  # m/s^2: about 1.7 deg of tilt error, or a poorly calibrated accelerometer
_INIT_VEL_SIGMA = 0.1  # m/s: vertical velocity at a baro start (a vehicle boots at rest; GPS soon refines it)


@dataclass
class PositionKfConfig:
    """Filter tuning (the module copies the ``EKF_*`` parameters here). Noise values are 1-sigma."""

    gps_delay_s: float = 0.12  # GPS measurement time = arrival stamp - this
    gps_pos_noise_m: float = 0.3  # horizontal GPS position
    gps_vel_noise_m_s: float = 0.1  # horizontal GPS velocity (vertical: x1.5)
    gps_alt_noise_m: float = 0.5  # GPS altitude: weighted low, it only steers the baro offset
    baro_noise_m: float = 0.15
    acc_noise: float = 0.3  # (m/s^2)/sqrt(Hz): white horizontal acceleration error density (tilt error too)
    acc_noise_z: float = 0.05  # (m/s^2)/sqrt(Hz): the same, vertical (no tilt error: nearer the sensor's own)
    acc_bias_noise: float = 0.02  # (m/s^3)/sqrt(Hz): random walk of the vertical accelerometer bias
    acc_bias_h_noise: float = 1.0  # (m/s^3)/sqrt(Hz): horizontal "bias" = g * AHRS tilt error: it moves fast
    baro_bias_noise: float = 0.005  # (m/s)/sqrt(Hz): random walk of the baro offset
    acc_bias_feed: float = 0.3  # fraction of the horizontal bias removed in acceleration_ahrs (loop gain)
    gate_sigma: float = 5.0  # innovation gate, in standard deviations
    reset_timeout_s: float = 2.0  # rejected this long -> reset / re-reference
    noaid_timeout_s: float = 5.0  # no accepted aid this long -> the channel is flagged invalid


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


class PositionKF:
    """Per-axis Kalman filter with delayed-measurement fusion; see the module docstring.

    Times are integer microseconds on the autopilot clock (``timestamp_sample_us``). Call
    :meth:`predict` for every IMU sample, then :meth:`fuse_baro` / :meth:`fuse_gps` for any new
    sample (stamped at or before the last prediction).
    """

    def __init__(self, cfg: PositionKfConfig | None = None) -> None:
        self.cfg = PositionKfConfig()
        self.reset()
        self.configure(cfg or PositionKfConfig())

    # ------------------------------------------------------------------ setup
    def configure(self, cfg: PositionKfConfig) -> None:
        """Take new tuning without losing the state (parameters may change in flight)."""
        self.cfg = cfg
        self._delay_us = int(round(max(0.0, cfg.gps_delay_s) * 1e6))
        self._keep_us = self._delay_us + _HISTORY_MARGIN_US
        self._qa = cfg.acc_noise * cfg.acc_noise
        self._qaz = cfg.acc_noise_z * cfg.acc_noise_z
        self._qb = cfg.acc_bias_noise * cfg.acc_bias_noise
        self._qbh = cfg.acc_bias_h_noise * cfg.acc_bias_h_noise
        self._qc = cfg.baro_bias_noise * cfg.baro_bias_noise
        self._gate2 = cfg.gate_sigma * cfg.gate_sigma
        self._reset_us = int(cfg.reset_timeout_s * 1e6)
        self._noaid_us = int(cfg.noaid_timeout_s * 1e6)
        self._bias_feed = cfg.acc_bias_feed

    def reset(self) -> None:
        """Back to uninitialised (boot). Clears the counters too."""
        self._restart()
        self.gps_pos_rejects = 0
        self.gps_vel_rejects = 0
        self.gps_alt_rejects = 0
        self.baro_rejects = 0
        self.xy_resets = 0
        self.z_resets = 0  # height state jumped to the baro (or GPS when there is no baro)
        self.baro_rerefs = 0  # baro offset re-referenced (baro step)
        self.gps_alt_rerefs = 0  # GPS height re-referenced (GPS altitude step)
        self.bad_inputs = 0  # non-finite samples ignored
        self.divergences = 0  # non-finite state: restarted

    def _restart(self) -> None:
        """Forget the state, keep the counters (after a divergence the counts are the evidence)."""
        self._t_us = -1
        self._x = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]  # north, east, down
        self._u: Vec3 = (0.0, 0.0, 0.0)  # last good kinematic acceleration (NED)
        self._ph = _Cov(3, (1.0, 1.0, 1.0))
        self._pv = _Cov(4, (1.0, 1.0, 1.0, 1.0))
        self._h_init = False  # horizontal started (first GPS fix)
        self._v_init = False  # vertical started (first baro or GPS altitude)
        self._baro_init = False  # baro offset c known
        self._gps_ref_set = False
        self._ref_alt = math.nan
        self._gps_z_off = 0.0
        self._hist_t: list[int] = []
        self._hist_x: list[list[float]] = []  # [pn, vn, pe, ve, pd, vd] at each IMU sample
        # last time each aid was accepted / rejection began (us; -1 = never)
        self._h_aid_us = self._v_aid_us = -1
        self._gps_pos_ok_us = self._gps_alt_ok_us = self._baro_ok_us = -1
        self._gps_alt_seen_us = -1

    # ------------------------------------------------------------------ outputs
    @property
    def initialised(self) -> bool:
        return self._h_init or self._v_init

    @property
    def position(self) -> Vec3:
        x = self._x
        return (x[0][0], x[1][0], x[2][0])

    @property
    def velocity(self) -> Vec3:
        x = self._x
        return (x[0][1], x[1][1], x[2][1])

    @property
    def acceleration(self) -> Vec3:
        """Kinematic acceleration estimate: the last IMU sample in NED minus the estimated bias;
        0 on a channel that has not started (its raw input is not an estimate)."""
        x, u = self._x, self._u
        h, v = self._h_init, self._v_init
        return (u[0] - x[0][2] if h else 0.0, u[1] - x[1][2] if h else 0.0, u[2] - x[2][2] if v else 0.0)

    @property
    def acceleration_ahrs(self) -> Vec3:
        """The acceleration to hand to the AHRS's linear-acceleration compensation:
        ``u - acc_bias_feed * b`` horizontally, :attr:`acceleration` vertically.

        Why not simply :attr:`acceleration`: ``u = R_est f + g`` is built with the AHRS's own
        attitude, so inside the AHRS the ``u`` part cancels exactly and its whole accelerometer
        correction becomes the horizontal ``b`` (the filter's estimate of ``g * tilt error``): the
        AHRS and this filter form one loop, closed through GPS (late by EKF_GPS_DELAY and
        band-limited). At the full gain the loop rings; ``acc_bias_feed`` < 1 is the gain of that
        channel alone. The equilibrium is unchanged (the AHRS still drives ``b`` to 0). Measured in
        SIL on the paper's experiments (seeds 0-3): feed 1.0 -> angle-step 0.31-0.73 deg; 0.3 ->
        0.18-0.42 deg, with the rate step and position hold better too. A vertical error lies along
        gravity and cannot tilt the AHRS, so the vertical part is the estimate itself."""
        x, u = self._x, self._u
        k = self._bias_feed
        h = self._h_init
        return (u[0] - k * x[0][2] if h else 0.0, u[1] - k * x[1][2] if h else 0.0,
                u[2] - x[2][2] if self._v_init else 0.0)

    @property
    def accel_bias(self) -> Vec3:
        x = self._x
        return (x[0][2], x[1][2], x[2][2])

    @property
    def baro_offset_m(self) -> float:
        """``c``: baro reading (NED down) minus height. Starts at ``-baro_alt`` at the datum."""
        return self._x[2][3]

    @property
    def xy_valid(self) -> bool:
        return self._h_init and self._t_us - self._h_aid_us <= self._noaid_us

    @property
    def z_valid(self) -> bool:
        return self._v_init and self._t_us - self._v_aid_us <= self._noaid_us

    @property
    def ref_alt_amsl_m(self) -> float:
        """Altitude AMSL of the local origin (``z = 0``); NaN until the first GPS fix."""
        return self._ref_alt

    @property
    def time_us(self) -> int:
        return self._t_us

    def variances(self) -> tuple[Vec3, Vec3]:
        """(position, velocity) variances per axis (x and y share theirs)."""
        h, v = self._ph.P, self._pv.P
        return (h[0][0], h[0][0], v[0][0]), (h[1][1], h[1][1], v[1][1])

    # ------------------------------------------------------------------ prediction
    def predict(self, t_us: int, accel_ned: Vec3) -> None:
        """Propagate to ``t_us`` with the kinematic acceleration ``accel_ned`` (m/s^2, NED, gravity
        removed) and record the state in the history."""
        if self._t_us < 0:
            self._t_us = t_us
            if _isfinite(accel_ned[0] + accel_ned[1] + accel_ned[2]):
                self._u = (float(accel_ned[0]), float(accel_ned[1]), float(accel_ned[2]))
            return
        if t_us <= self._t_us:
            return
        dt = (t_us - self._t_us) * 1e-6
        if dt > _DT_MAX_S:
            dt = _DT_MAX_S
        self._t_us = t_us
        if _isfinite(accel_ned[0] + accel_ned[1] + accel_ned[2]):
            self._u = u = (float(accel_ned[0]), float(accel_ned[1]), float(accel_ned[2]))
        else:
            self.bad_inputs += 1
            u = self._u  # hold the last good sample
        h2 = 0.5 * dt * dt
        if self._h_init:
            for i in (0, 1):
                s = self._x[i]
                a = u[i] - s[2]
                s[0] += s[1] * dt + a * h2
                s[1] += a * dt
            self._ph.predict(dt, self._qa, self._qbh, 0.0)
        if self._v_init:
            s = self._x[2]
            a = u[2] - s[2]
            s[0] += s[1] * dt + a * h2
            s[1] += a * dt
            self._pv.predict(dt, self._qaz, self._qb, self._qc)
        if not self.initialised:
            return
        x = self._x
        self._hist_t.append(t_us)
        self._hist_x.append([x[0][0], x[0][1], x[1][0], x[1][1], x[2][0], x[2][1]])
        ht = self._hist_t
        if len(ht) > 8 and ht[0] < t_us - 2 * self._keep_us:  # trim in chunks, not every sample
            k = bisect_left(ht, t_us - self._keep_us)
            del ht[:k]
            del self._hist_x[:k]
        if not _isfinite(x[0][0] + x[0][1] + x[1][0] + x[1][1] + x[2][0] + x[2][1]):
            self.divergences += 1
            self._restart()

    # ------------------------------------------------------------------ history helpers
    def _state_at(self, t_us: int) -> list[float]:
        """[pn, vn, pe, ve, pd, vd] at ``t_us`` from the history (the newest entry at or before it,
        moved on with its own velocity; the oldest one, moved back, if ``t_us`` is older)."""
        ht = self._hist_t
        if not ht:
            x = self._x
            e = [x[0][0], x[0][1], x[1][0], x[1][1], x[2][0], x[2][1]]
            tk = self._t_us
        else:
            i = bisect_right(ht, t_us) - 1
            if i < 0:
                i = 0
            e = list(self._hist_x[i])
            tk = ht[i]
        d = (t_us - tk) * 1e-6
        if d:
            e[0] += e[1] * d
            e[2] += e[3] * d
            e[4] += e[5] * d
        return e

    def _patch(self, axis: int, dx: list[float], since_us: int) -> None:
        """Apply the correction ``dx`` (made at now) to the history from ``since_us`` on:
        entry ``k`` gets ``Phi(t_k - now) dx``."""
        ht, hx = self._hist_t, self._hist_x
        dp, dv, db = dx[0], dx[1], dx[2]
        if not (dp or dv or db):
            return
        now = self._t_us
        j = 2 * axis
        for k in range(bisect_left(ht, since_us), len(ht)):
            tau = (ht[k] - now) * 1e-6
            e = hx[k]
            e[j] += dp + dv * tau - 0.5 * db * tau * tau
            e[j + 1] += dv - db * tau

    def _shift(self, axis: int, dp: float, dv: float) -> None:
        """A reset: move the state and its whole history by (dp, dv)."""
        s = self._x[axis]
        s[0] += dp
        s[1] += dv
        j = 2 * axis
        for e in self._hist_x:
            e[j] += dp
            e[j + 1] += dv

    def _meas_time(self, t_us: int, delay_us: int) -> int:
        t_m = t_us - delay_us
        return self._t_us if t_m > self._t_us else t_m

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
