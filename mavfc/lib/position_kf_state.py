"""The position filter's state, tuning, prediction and delayed-measurement history (plain floats):
:class:`PositionKfState`, the base class of :class:`mavfc.lib.position_estimator.PositionKF`,
which adds the GPS and barometer fusion. Split along that seam to keep each file readable: this
file is what runs for every IMU sample (propagating the state and recording it), that one what runs
per measurement (innovations, gating, resets; the design notes and measurement models are there).
Every attribute of the filter, the fusion's counters and timers included, is created here in
:meth:`PositionKfState.reset` / :meth:`PositionKfState._restart`, so the fusion methods only use
declared state. The covariance algebra is in :mod:`mavfc.lib.position_kf_cov`.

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

**History.** The filter keeps a short history of its own (corrected) states at the IMU rate,
``[pn, vn, pe, ve, pd, vd]`` for ``EKF_GPS_DELAY`` plus a margin: a delayed measurement reads the
state at its sample time from it (:meth:`PositionKfState._state_at`), its correction is carried
into it (:meth:`PositionKfState._patch`) and a reset moves it whole
(:meth:`PositionKfState._shift`); :mod:`mavfc.lib.position_estimator` derives why.

**Validity.** ``xy_valid`` / ``z_valid`` are false until the first GPS fix / first height
measurement, and again when no aid has been accepted for ``EKF_NOAID_TOUT`` (dead reckoning).

**Outputs.** :attr:`PositionKfState.acceleration` is the estimate ``u - b``.
:attr:`PositionKfState.acceleration_ahrs` removes only a share ``acc_bias_feed`` of the horizontal
``b``: the AHRS compensating with ``u`` (built from its own attitude) sees ``b`` as its whole
tilt correction, and that share is the gain of the AHRS-estimator loop (see the property).

**Robustness.** Non-finite inputs are ignored (a non-finite accelerometer sample is replaced by
the last good one); a non-finite state (should never happen) resets the filter.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass

from mavfc.lib.position_kf_cov import _Cov

Vec3 = tuple[float, float, float]

_isfinite = math.isfinite
_DT_MAX_S = 0.1  # a longer IMU gap is predicted as 0.1 s: better a small position error than a wild one
_HISTORY_MARGIN_US = 150_000  # history kept beyond the GPS delay (GPS jitter, baro, polling)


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


class PositionKfState:
    """The filter's state, tuning, outputs, prediction and history; see the module docstring.
    Not used on its own: :class:`mavfc.lib.position_estimator.PositionKF` is the filter."""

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

    def set_origin_alt(self, alt_amsl_m: float) -> None:
        """The local origin's altitude given from outside (SET_GPS_GLOBAL_ORIGIN, flight without
        GPS): ``z = 0`` is at ``alt_amsl_m``; a GPS altitude fused later is referred to it."""
        self._ref_alt = alt_amsl_m
        self._gps_ref_set = True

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
