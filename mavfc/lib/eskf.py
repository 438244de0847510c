"""Error-state Kalman filter (ESKF): attitude, velocity, position, gyro bias, accelerometer bias and
the barometer offset estimated together from IMU + GPS + baro + magnetometer heading (+ optional
external vision position / yaw), as PX4's EKF2 and ArduPilot's EKF3 do. Plain floats.

Why one filter: with a separate AHRS and position filter, the AHRS corrects its tilt from the
accelerometer direction, which is wrong in accelerated flight unless the position filter's
acceleration is fed back, and that filter's horizontal "bias" state then absorbs the AHRS's tilt
error: the two loops feed each other. Here the tilt is a state of the navigation filter; GPS
velocity observes it (a tilt error ``dtheta`` makes the velocity drift at ``g x dtheta``), and
the accelerometer is only integrated, never trusted as a gravity reference, so acceleration
does not pull the attitude.

**Nominal state** (propagated per IMU sample, cheap): ``p`` (NED, m), ``v`` (NED, m/s), ``q``
(body FRD -> NED), ``bg`` (rad/s), ``ba`` (m/s^2, body), ``c`` (baro offset: ``-alt_baro = p_d +
c``)::

    w = gyro - bg,  f = accel - ba,  a = R(q) f + (0, 0, g)
    p += v dt + a dt^2 / 2,   v += a dt,   q <- q (x) Exp(w dt)

**Error state** (16): ``dp, dv, dtheta, dbg, dba, dc`` with the attitude error in the *world*
frame (``q_true = Exp(dtheta) (x) q``), so its block of F is the identity (sparser than the body
form). Over an interval ``T`` with mean world specific force ``s = R f``::

    dp' = dp + T dv
    dv' = dv - T [s]x dtheta - T R dba
    dtheta' = dtheta - T R dbg
    dbg, dba, dc: random walks

The covariance is propagated at ``pred_rate_hz`` (default 100 Hz, as EKF2 runs its filter at a
lower rate than the IMU), ``P <- F P F^T + Q`` as two passes of a row operation that touches only
rows 0-8 (the only rows of F that differ from I), written as list comprehensions. Measured
against ``F @ P @ F.T`` in numpy: see ``tests/lib/test_lib_eskf.py::test_cost`` (printed with
``-s``); the pure-float version is used unless numpy is faster.

**Measurements** (scalar, sequential; sparse rows ``H`` as ``((index, value), ...)``):
GPS position and velocity, GPS altitude (weighted low: it only steers the baro offset), baro
height, magnetometer heading (tilt-compensated, declination applied by the caller), vision
position and yaw.

**Delay compensation.** A measurement taken at ``t_m = t - T`` is compared with the state at
``t_m`` from a short history of the filter's own (corrected) states, and the correction is made
to the *current* state with ``H_eff = H Phi(-T)``: position ``dp - T dv``, velocity ``dv + T
([s]x dtheta + R dba)``. The history is kept corrected in O(1) per update: each entry stores the
running sums ``S1 = sum(dp - t_c dv)`` and ``S2 = sum(dv)`` of the corrections at the time it was
stored; the corrected state at ``t_k`` is ``p_k + (S1 - S1_k) + t_k (S2 - S2_k)``, ``v_k + (S2 -
S2_k)``.

**Gating, resets, validity**: a measurement with ``y^2 > gate^2 S`` is rejected (GPS horizontal
position and velocity as pairs). GPS position rejected for ``reset_timeout_s`` while fixes keep
coming resets the horizontal position and velocity to GPS; a baro rejected that long is
re-referenced (``c += y``). ``xy_valid`` / ``z_valid`` need an accepted aid within
``noaid_timeout_s``. Without any horizontal aid the filter fuses its last known position (PX4's
"fake position", noise ``fake_pos_noise_m``) so the tilt and velocity stay bounded on the ground.
Non-finite inputs are ignored; a non-finite state restarts the filter.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

_G = 9.80665
_isfinite = math.isfinite
_sqrt = math.sqrt
_N = 16
_P_MIN = 1e-14
_DT_MAX_S = 0.05
_HISTORY_MARGIN_US = 150_000
_ORIGIN_VAR = 0.01 ** 2  # m^2: horizontal position variance at the first fix (the origin, up to its noise)
# initial 1-sigma uncertainties
_INIT_POS = 0.5
_INIT_VEL = 0.3
_INIT_TILT = 0.05  # rad (the first accelerometer sample levels it)
_INIT_YAW = 0.5  # rad (0.05 with a magnetometer)


@dataclass
class EskfConfig:
    """Tuning (the module copies the ``EKF2_*`` parameters here). Noise values are 1-sigma;
    process noises are densities."""

    gyro_noise: float = 5e-4  # rad/s/sqrt(Hz): gyro white noise (+ model error)
    accel_noise: float = 0.005  # m/s^2/sqrt(Hz): accelerometer white noise (+ DLPF lag, vibration), horizontal
    accel_noise_z: float = 0.005  # the same, vertical (sets how far the height trusts the IMU over the baro)
    gyro_bias_noise: float = 1e-5  # rad/s^2/sqrt(Hz): gyro bias random walk
    accel_bias_noise: float = 3e-4  # m/s^3/sqrt(Hz): accelerometer bias random walk
    baro_bias_noise: float = 0.002  # m/s/sqrt(Hz): baro offset random walk
    gps_delay_s: float = 0.12
    gps_pos_noise_m: float = 1.0  # white-noise stand-in for the receiver's slowly wandering bias: weighted low
    gps_vel_noise_m_s: float = 0.03  # Doppler velocity is unbiased: it carries the position between fixes
    gps_vz_noise_m_s: float = 0.06
    gps_alt_noise_m: float = 1.0
    baro_noise_m: float = 0.15
    heading_noise_rad: float = 0.05
    ev_delay_s: float = 0.0
    ev_pos_noise_m: float = 0.1
    ev_yaw_noise_rad: float = 0.05
    fake_pos_noise_m: float = 0.5
    gate_sigma: float = 5.0
    reset_timeout_s: float = 2.0
    noaid_timeout_s: float = 5.0
    pred_rate_hz: float = 100.0
    gyro_bias_init: float = 0.004  # rad/s: 1-sigma at start (a calibrated MEMS gyro)
    accel_bias_init: float = 0.02  # m/s^2: 1-sigma at start (a calibrated accelerometer). Horizontally the
    # bias is unobservable until the vehicle turns, so this prior is what the filter believes then


def _eye_diag(d: list[float]) -> list[list[float]]:
    P = [[0.0] * _N for _ in range(_N)]
    for i, v in enumerate(d):
        P[i][i] = v
    return P


def _rot(q: Quat) -> tuple[float, ...]:
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def _rowop(M: list[list[float]], T: float, s: Vec3, R: tuple[float, ...]) -> list[list[float]]:
    """``F M`` for the F of the module docstring (rows 9-15 of F are the identity)."""
    m3, m4, m5, m6, m7, m8 = M[3], M[4], M[5], M[6], M[7], M[8]
    g0, g1, g2, a0, a1, a2 = M[9], M[10], M[11], M[12], M[13], M[14]
    s0, s1, s2 = T * s[0], T * s[1], T * s[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (T * r for r in R)
    return [
        [x + T * y for x, y in zip(M[0], m3)],
        [x + T * y for x, y in zip(M[1], m4)],
        [x + T * y for x, y in zip(M[2], m5)],
        [v + s2 * t1 - s1 * t2 - r00 * b0 - r01 * b1 - r02 * b2
         for v, t1, t2, b0, b1, b2 in zip(m3, m7, m8, a0, a1, a2)],
        [v - s2 * t0 + s0 * t2 - r10 * b0 - r11 * b1 - r12 * b2
         for v, t0, t2, b0, b1, b2 in zip(m4, m6, m8, a0, a1, a2)],
        [v + s1 * t0 - s0 * t1 - r20 * b0 - r21 * b1 - r22 * b2
         for v, t0, t1, b0, b1, b2 in zip(m5, m6, m7, a0, a1, a2)],
        [t - r00 * c0 - r01 * c1 - r02 * c2 for t, c0, c1, c2 in zip(m6, g0, g1, g2)],
        [t - r10 * c0 - r11 * c1 - r12 * c2 for t, c0, c1, c2 in zip(m7, g0, g1, g2)],
        [t - r20 * c0 - r21 * c1 - r22 * c2 for t, c0, c1, c2 in zip(m8, g0, g1, g2)],
        *M[9:],
    ]


def propagate_covariance(P: list[list[float]], T: float, s: Vec3, R: tuple[float, ...],
                         qdiag: list[float]) -> list[list[float]]:
    """``F P F^T + diag(qdiag)`` (P symmetric): ``F (F P)^T`` with the sparse row operation."""
    N = _rowop(P, T, s, R)
    out = _rowop([list(r) for r in zip(*N)], T, s, R)
    for i in range(_N):
        out[i][i] += qdiag[i]
    return out


class Eskf:
    """The filter; see the module docstring. Times are integer microseconds (sample times)."""

    def __init__(self, cfg: EskfConfig | None = None) -> None:
        self.cfg = EskfConfig()
        self.configure(cfg or EskfConfig())
        self.reset()

    # ------------------------------------------------------------------ setup
    def configure(self, cfg: EskfConfig) -> None:
        """New tuning without losing the state (parameters may change in flight)."""
        self.cfg = cfg
        self._gps_delay_us = int(round(max(0.0, cfg.gps_delay_s) * 1e6))
        self._ev_delay_us = int(round(max(0.0, cfg.ev_delay_s) * 1e6))
        self._keep_us = max(self._gps_delay_us, self._ev_delay_us) + _HISTORY_MARGIN_US
        self._pred_us = int(1e6 / max(1.0, cfg.pred_rate_hz))
        self._gate2 = cfg.gate_sigma ** 2
        self._reset_us = int(cfg.reset_timeout_s * 1e6)
        self._noaid_us = int(cfg.noaid_timeout_s * 1e6)

    def reset(self) -> None:
        """Back to uninitialised (boot), counters cleared."""
        self._restart()
        self.gps_pos_rejects = self.gps_vel_rejects = self.gps_alt_rejects = 0
        self.baro_rejects = self.heading_rejects = self.ev_rejects = 0
        self.xy_resets = self.baro_rerefs = 0
        self.bad_inputs = self.divergences = 0

    def _restart(self) -> None:
        self._t_us = -1
        self._t0_us = 0
        self._p = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._q: Quat = (1.0, 0.0, 0.0, 0.0)
        self._bg = [0.0, 0.0, 0.0]
        self._ba = [0.0, 0.0, 0.0]
        self._c = 0.0
        self._R = _rot(self._q)
        self._rates: Vec3 = (0.0, 0.0, 0.0)
        self._acc: Vec3 = (0.0, 0.0, 0.0)  # kinematic acceleration, NED
        self._s: Vec3 = (0.0, 0.0, -_G)  # last world specific force
        self._sacc = [0.0, 0.0, 0.0]  # sum of s * dt since the last covariance step
        self._tacc = 0.0
        self._next_pred_us = 0
        self.P = _eye_diag([_INIT_POS ** 2] * 3 + [_INIT_VEL ** 2] * 3 + [_INIT_TILT ** 2] * 2 + [_INIT_YAW ** 2]
                           + [self.cfg.gyro_bias_init ** 2] * 3 + [self.cfg.accel_bias_init ** 2] * 3 + [1.0])
        self._S1: Vec3 = (0.0, 0.0, 0.0)
        self._S2: Vec3 = (0.0, 0.0, 0.0)
        self._hist_t: list[int] = []
        self._hist: list[tuple[float, Vec3, Vec3, Vec3, Vec3]] = []
        self._aligned = False
        self._h_init = False  # horizontal position from an aid (GPS / vision)
        self._v_init = False
        self._baro_init = False
        self._ref_alt = math.nan
        self._h_aid_us = self._v_aid_us = -1
        self._gps_pos_ok_us = self._baro_ok_us = -1
        self._fake_next_us = 0
        self._fake_pos: tuple[float, float] | None = None
        self._yaw_aligned = False

    # ------------------------------------------------------------------ outputs
    @property
    def initialised(self) -> bool:
        return self._aligned

    @property
    def q(self) -> Quat:
        return self._q

    @property
    def rates(self) -> Vec3:
        """Bias-corrected body rates of the last IMU sample (rad/s, FRD)."""
        return self._rates

    @property
    def position(self) -> Vec3:
        p = self._p
        return (p[0], p[1], p[2])

    @property
    def velocity(self) -> Vec3:
        v = self._v
        return (v[0], v[1], v[2])

    @property
    def acceleration(self) -> Vec3:
        return self._acc

    @property
    def gyro_bias(self) -> Vec3:
        b = self._bg
        return (b[0], b[1], b[2])

    @property
    def accel_bias(self) -> Vec3:
        b = self._ba
        return (b[0], b[1], b[2])

    @property
    def baro_offset(self) -> float:
        return self._c

    @property
    def ref_alt_amsl_m(self) -> float:
        return self._ref_alt

    @property
    def xy_valid(self) -> bool:
        return self._h_init and self._t_us - self._h_aid_us <= self._noaid_us

    @property
    def z_valid(self) -> bool:
        return self._v_init and self._t_us - self._v_aid_us <= self._noaid_us

    def variances(self) -> list[float]:
        return [self.P[i][i] for i in range(_N)]

    # ------------------------------------------------------------------ prediction
    def align(self, accel: Vec3, mag: Vec3 | None = None, mag_decl_rad: float = 0.0) -> bool:
        """Level from one accelerometer sample at rest (and head from the magnetometer)."""
        ax, ay, az = accel
        n = _sqrt(ax * ax + ay * ay + az * az)
        if not (0.5 * _G < n < 1.5 * _G):
            return False
        roll = math.atan2(-ay, -az)
        pitch = math.atan2(ax, _sqrt(ay * ay + az * az))
        yaw = 0.0
        if mag is not None and _isfinite(mag[0] + mag[1] + mag[2]):
            yaw_m = _mag_heading(_q_from_euler(roll, pitch, 0.0), mag)
            if yaw_m is not None:
                yaw = yaw_m + mag_decl_rad
                self.P[8][8] = 0.05 ** 2
                self._yaw_aligned = True
        self._q = _q_from_euler(roll, pitch, yaw)
        self._R = _rot(self._q)
        self._aligned = True
        return True

    def predict(self, t_us: int, gyro: Vec3, accel: Vec3) -> None:
        """One IMU sample (FRD, rad/s and specific force m/s^2), taken at ``t_us``."""
        if not self._aligned:
            return
        gx, gy, gz = gyro
        ax, ay, az = accel
        if not _isfinite(gx + gy + gz + ax + ay + az):
            self.bad_inputs += 1
            return
        if self._t_us < 0:
            self._t_us = self._t0_us = t_us
            self._next_pred_us = t_us + self._pred_us
            self._push_history()
            return
        dt = (t_us - self._t_us) * 1e-6
        if dt <= 0.0:
            return
        if dt > _DT_MAX_S:
            dt = _DT_MAX_S
        self._t_us = t_us
        bg, ba = self._bg, self._ba
        wx, wy, wz = gx - bg[0], gy - bg[1], gz - bg[2]
        fx, fy, fz = ax - ba[0], ay - ba[1], az - ba[2]
        R = self._R
        sx = R[0] * fx + R[1] * fy + R[2] * fz
        sy = R[3] * fx + R[4] * fy + R[5] * fz
        sz = R[6] * fx + R[7] * fy + R[8] * fz
        axn, ayn, azn = sx, sy, sz + _G
        p, v = self._p, self._v
        h2 = 0.5 * dt * dt
        p[0] += v[0] * dt + axn * h2
        p[1] += v[1] * dt + ayn * h2
        p[2] += v[2] * dt + azn * h2
        v[0] += axn * dt
        v[1] += ayn * dt
        v[2] += azn * dt
        # q <- q (x) Exp(w dt), second-order accurate for the small rotations of one sample
        hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
        c = 1.0 - 0.5 * (hx * hx + hy * hy + hz * hz)
        q0, q1, q2, q3 = self._q
        n0 = q0 * c - q1 * hx - q2 * hy - q3 * hz
        n1 = q0 * hx + q1 * c + q2 * hz - q3 * hy
        n2 = q0 * hy - q1 * hz + q2 * c + q3 * hx
        n3 = q0 * hz + q1 * hy - q2 * hx + q3 * c
        inv = 1.0 / _sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
        self._q = (n0 * inv, n1 * inv, n2 * inv, n3 * inv)
        self._R = _rot(self._q)
        self._rates = (wx, wy, wz)
        self._acc = (axn, ayn, azn)
        self._s = (sx, sy, sz)
        sa = self._sacc
        sa[0] += sx * dt
        sa[1] += sy * dt
        sa[2] += sz * dt
        self._tacc += dt
        self._push_history()
        if t_us >= self._next_pred_us:
            self._next_pred_us += self._pred_us
            if self._next_pred_us <= t_us:
                self._next_pred_us = t_us + self._pred_us
            self._predict_covariance()
            if self._h_init and t_us - self._h_aid_us <= self._noaid_us:
                self._fake_pos = None
            elif t_us >= self._fake_next_us:
                self._fake_next_us = t_us + 100_000
                self._fuse_fake_position()
        if not _isfinite(p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + n0):
            self.divergences += 1
            self._restart()

    def _predict_covariance(self) -> None:
        T = self._tacc
        if T <= 0.0:
            return
        inv = 1.0 / T
        sa = self._sacc
        s = (sa[0] * inv, sa[1] * inv, sa[2] * inv)
        cfg = self.cfg
        qv = cfg.accel_noise ** 2 * T
        qvz = cfg.accel_noise_z ** 2 * T
        qt = cfg.gyro_noise ** 2 * T
        qg = cfg.gyro_bias_noise ** 2 * T
        qa = cfg.accel_bias_noise ** 2 * T
        qc = cfg.baro_bias_noise ** 2 * T
        k = T * T / 3.0
        self.P = propagate_covariance(self.P, T, s, self._R, [qv * k, qv * k, qvz * k, qv, qv, qvz, qt, qt, qt,
                                                              qg, qg, qg, qa, qa, qa, qc])
        self._sacc = [0.0, 0.0, 0.0]
        self._tacc = 0.0

    # ------------------------------------------------------------------ history (delay compensation)
    def _push_history(self) -> None:
        ht, h = self._hist_t, self._hist
        ht.append(self._t_us)
        h.append(((self._t_us - self._t0_us) * 1e-6, self.position, self.velocity, self._S1, self._S2))
        if len(ht) > 64 and ht[0] < self._t_us - self._keep_us - 100_000:
            k = bisect_left(ht, self._t_us - self._keep_us)
            del ht[:k]
            del h[:k]

    def _state_at(self, t_us: int) -> tuple[Vec3, Vec3]:
        """Corrected position and velocity at ``t_us`` (nearest stored sample at or after it)."""
        ht = self._hist_t
        if not ht or t_us >= self._t_us:
            return self.position, self.velocity
        k = min(bisect_left(ht, t_us), len(ht) - 1)
        tk, p, v, s1, s2 = self._hist[k]
        S1, S2 = self._S1, self._S2
        d2 = (S2[0] - s2[0], S2[1] - s2[1], S2[2] - s2[2])
        return ((p[0] + S1[0] - s1[0] + tk * d2[0], p[1] + S1[1] - s1[1] + tk * d2[1],
                 p[2] + S1[2] - s1[2] + tk * d2[2]), (v[0] + d2[0], v[1] + d2[1], v[2] + d2[2]))

    def _delay(self, t_sample_us: int) -> float:
        return max(0.0, (self._t_us - t_sample_us) * 1e-6)

    # ------------------------------------------------------------------ the update
    def _innov(self, H: tuple[tuple[int, float], ...], r: float) -> tuple[list[float], float]:
        P = self.P
        if len(H) == 1:
            i, h = H[0]
            ph = [h * x for x in P[i]]
        else:
            ph = [0.0] * _N
            for i, h in H:
                ph = [a + h * b for a, b in zip(ph, P[i])]
        return ph, sum(h * ph[i] for i, h in H) + r

    def _update(self, ph: list[float], s: float, y: float) -> None:
        """Apply ``K = P H^T / S`` with innovation ``y``: covariance, then inject into the nominal state."""
        inv = 1.0 / s
        P = self.P
        for i in range(_N):
            k = ph[i] * inv
            if k:
                P[i] = [a - k * b for a, b in zip(P[i], ph)]
        for i in range(_N):
            if P[i][i] < _P_MIN:
                P[i][i] = _P_MIN
        k = y * inv
        self._inject([k * x for x in ph])

    def _inject(self, dx: list[float]) -> None:
        p, v = self._p, self._v
        dp, dv = dx[0:3], dx[3:6]
        for i in range(3):
            p[i] += dp[i]
            v[i] += dv[i]
        ts = (self._t_us - self._t0_us) * 1e-6
        S1, S2 = self._S1, self._S2
        self._S1 = (S1[0] + dp[0] - ts * dv[0], S1[1] + dp[1] - ts * dv[1], S1[2] + dp[2] - ts * dv[2])
        self._S2 = (S2[0] + dv[0], S2[1] + dv[1], S2[2] + dv[2])
        ex, ey, ez = dx[6], dx[7], dx[8]
        if ex or ey or ez:  # q <- Exp(dtheta) (x) q (world-frame error)
            q0, q1, q2, q3 = self._q
            hx, hy, hz = 0.5 * ex, 0.5 * ey, 0.5 * ez
            n0 = q0 - hx * q1 - hy * q2 - hz * q3
            n1 = q1 + hx * q0 + hy * q3 - hz * q2
            n2 = q2 - hx * q3 + hy * q0 + hz * q1
            n3 = q3 + hx * q2 - hy * q1 + hz * q0
            inv = 1.0 / _sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
            self._q = (n0 * inv, n1 * inv, n2 * inv, n3 * inv)
            self._R = _rot(self._q)
        bg, ba = self._bg, self._ba
        for i in range(3):
            bg[i] += dx[9 + i]
            ba[i] += dx[12 + i]
        self._c += dx[15]

    def _scalar(self, H: tuple[tuple[int, float], ...], r: float, y: float) -> bool:
        ph, s = self._innov(H, r)
        if y * y > self._gate2 * s:
            return False
        self._update(ph, s, y)
        return True

    def _vel_row(self, i: int, T: float) -> tuple[tuple[int, float], ...]:
        """``H_eff`` of velocity axis ``i`` measured ``T`` s ago: ``dv + T ([s]x dtheta + R dba)``."""
        s0, s1, s2 = self._s
        R = self._R
        if i == 0:
            th = ((7, -T * s2), (8, T * s1))
        elif i == 1:
            th = ((6, T * s2), (8, -T * s0))
        else:
            th = ((6, -T * s1), (7, T * s0))
        return ((3 + i, 1.0), *th, (12, T * R[3 * i]), (13, T * R[3 * i + 1]), (14, T * R[3 * i + 2]))

    # ------------------------------------------------------------------ aids
    def fuse_gps(self, t_us: int, north_m: float, east_m: float, alt_amsl_m: float, vel_ned: Vec3) -> None:
        """One GPS fix stamped on arrival at ``t_us`` (measured ``gps_delay_s`` earlier), local NED."""
        if self._t_us < 0:
            return
        if not _isfinite(north_m + east_m + vel_ned[0] + vel_ned[1] + vel_ned[2]):
            self.bad_inputs += 1
            return
        cfg = self.cfg
        t_m = t_us - self._gps_delay_us
        T = self._delay(t_m)
        now = self._t_us
        rp, rv = cfg.gps_pos_noise_m ** 2, cfg.gps_vel_noise_m_s ** 2
        if not self._h_init:  # first fix: the horizontal position and velocity are the GPS's
            self._reset_horizontal(north_m + vel_ned[0] * T, east_m + vel_ned[1] * T, vel_ned[0], vel_ned[1])
            # The first fix is the origin of the local frame: there the position is known exactly (by
            # definition), so later fixes carry only the receiver's drift, not a re-averaged origin.
            self._reset_state_cov(0, _ORIGIN_VAR)
            self._reset_state_cov(1, _ORIGIN_VAR)
            self._h_init = True
            self._gps_pos_ok_us = self._h_aid_us = now
            return
        # horizontal position, as a pair
        pm, vm = self._state_at(t_m)
        yn, ye = north_m - pm[0], east_m - pm[1]
        hn, he = ((0, 1.0), (3, -T)), ((1, 1.0), (4, -T))
        phn, sn = self._innov(hn, rp)
        _, se = self._innov(he, rp)
        if yn * yn > self._gate2 * sn or ye * ye > self._gate2 * se:
            self.gps_pos_rejects += 1
            if now - self._gps_pos_ok_us > self._reset_us:
                self._reset_horizontal(north_m + vel_ned[0] * T, east_m + vel_ned[1] * T, vel_ned[0], vel_ned[1])
                self.xy_resets += 1
                self._gps_pos_ok_us = self._h_aid_us = now
                return
        else:
            self._update(phn, sn, yn)
            pm, vm = self._state_at(t_m)
            phe, se = self._innov(he, rp)
            self._update(phe, se, east_m - pm[1])
            self._gps_pos_ok_us = self._h_aid_us = now
        # velocity, horizontal as a pair, then vertical
        pm, vm = self._state_at(t_m)
        hvn, hve = self._vel_row(0, T), self._vel_row(1, T)
        yn, ye = vel_ned[0] - vm[0], vel_ned[1] - vm[1]
        phn, sn = self._innov(hvn, rv)
        _, se = self._innov(hve, rv)
        if yn * yn > self._gate2 * sn or ye * ye > self._gate2 * se:
            self.gps_vel_rejects += 1
        else:
            self._update(phn, sn, yn)
            pm, vm = self._state_at(t_m)
            phe, se = self._innov(hve, rv)
            self._update(phe, se, vel_ned[1] - vm[1])
        pm, vm = self._state_at(t_m)
        if not self._scalar(self._vel_row(2, T), cfg.gps_vz_noise_m_s ** 2, vel_ned[2] - vm[2]):
            self.gps_vel_rejects += 1
        if _isfinite(alt_amsl_m):
            self._fuse_gps_alt(alt_amsl_m, t_m, T)

    def _fuse_gps_alt(self, alt: float, t_m: int, T: float) -> None:
        if not self._v_init:  # no baro: GPS altitude is the datum
            self._ref_alt = alt
            self._v_init = True
            self._v_aid_us = self._t_us
            return
        if not _isfinite(self._ref_alt):  # baro first: the height keeps its origin, GPS is referred to it
            pm, _ = self._state_at(t_m)
            self._ref_alt = alt + pm[2]
            return
        pm, _ = self._state_at(t_m)
        y = -(alt - self._ref_alt) - pm[2]
        if self._scalar(((2, 1.0), (5, -T)), self.cfg.gps_alt_noise_m ** 2, y):
            self._v_aid_us = self._t_us
        else:
            self.gps_alt_rejects += 1

    def _reset_horizontal(self, n: float, e: float, vn: float, ve: float) -> None:
        dx = [0.0] * _N
        dx[0], dx[1] = n - self._p[0], e - self._p[1]
        dx[3], dx[4] = vn - self._v[0], ve - self._v[1]
        self._inject(dx)
        cfg = self.cfg
        for i, var in ((0, cfg.gps_pos_noise_m ** 2), (1, cfg.gps_pos_noise_m ** 2),
                       (3, cfg.gps_vel_noise_m_s ** 2), (4, cfg.gps_vel_noise_m_s ** 2)):
            self._reset_state_cov(i, var)

    def _reset_state_cov(self, i: int, var: float) -> None:
        P = self.P
        for j in range(_N):
            P[i][j] = 0.0
            P[j][i] = 0.0
        P[i][i] = var

    def fuse_baro(self, t_us: int, alt_amsl_m: float) -> None:
        """One barometric altitude (AMSL from pressure), sampled at ``t_us``."""
        if self._t_us < 0:
            return
        if not _isfinite(alt_amsl_m):
            self.bad_inputs += 1
            return
        now = self._t_us
        r = self.cfg.baro_noise_m ** 2
        zb = -alt_amsl_m
        if not self._v_init:  # boot height is 0 by definition; the reading's noise belongs to c
            self._p[2] = 0.0
            self._v[2] = 0.0
            self._reset_state_cov(2, _P_MIN)
            self._reset_state_cov(5, 0.1 ** 2)
            self._c = zb
            self._reset_state_cov(15, r)
            self._v_init = self._baro_init = True
            self._baro_ok_us = self._v_aid_us = now
            return
        if not self._baro_init:
            pm, _ = self._state_at(t_us)
            self._c = zb - pm[2]
            self._reset_state_cov(15, r)
            self._baro_init = True
            self._baro_ok_us = now
            return
        T = self._delay(t_us)
        pm, _ = self._state_at(t_us)
        y = zb - (pm[2] + self._c)
        if self._scalar(((2, 1.0), (5, -T), (15, 1.0)), r, y):
            self._baro_ok_us = self._v_aid_us = now
            return
        self.baro_rejects += 1
        if now - self._baro_ok_us > self._reset_us:  # the baro stepped and stays there: re-reference
            self._c += y
            self._reset_state_cov(15, r)
            self.baro_rerefs += 1
            self._baro_ok_us = self._v_aid_us = now

    def fuse_mag_heading(self, mag_frd: Vec3, decl_rad: float = 0.0) -> None:
        """Heading from one magnetometer sample (any unit), tilt-compensated with the current
        attitude; ``decl_rad`` turns magnetic into true north."""
        if self._t_us < 0 or not _isfinite(mag_frd[0] + mag_frd[1] + mag_frd[2]):
            return
        roll, pitch, yaw = _euler(self._q)
        yaw_m = _mag_heading(_q_from_euler(roll, pitch, 0.0), mag_frd)
        if yaw_m is None:
            return
        if not self._yaw_aligned:  # aligned before the first magnetometer sample: take its heading
            self._yaw_reset(_wrap(yaw_m + decl_rad - yaw), self.cfg.heading_noise_rad ** 2)
            return
        if not self._yaw_obs(_wrap(yaw_m + decl_rad - yaw), self.cfg.heading_noise_rad ** 2):
            self.heading_rejects += 1

    def _yaw_reset(self, dyaw: float, var: float) -> None:
        h = 0.5 * dyaw
        q0, q1, q2, q3 = self._q
        c, sn = math.cos(h), math.sin(h)
        self._q = (c * q0 - sn * q3, c * q1 - sn * q2, c * q2 + sn * q1, c * q3 + sn * q0)
        self._R = _rot(self._q)
        self._reset_state_cov(8, var)
        self._yaw_aligned = True

    def _yaw_obs(self, y: float, r: float) -> bool:
        """Yaw measurement: a rotation about world down changes the ZYX yaw one to one."""
        return self._scalar(((8, 1.0),), r, y)

    def fuse_vision(self, t_us: int, position_ned_m: Vec3, yaw_rad: float = math.nan, use_hpos: bool = True,
                    use_vpos: bool = True, use_yaw: bool = True, pos_var_m2: float = math.nan) -> None:
        """External vision / motion-capture position (local NED, sampled at ``t_us`` minus
        ``ev_delay_s``) and optionally yaw. ``pos_var_m2`` (if finite and larger) overrides the
        configured noise."""
        if self._t_us < 0:
            return
        x, y_, z = position_ned_m
        cfg = self.cfg
        r = cfg.ev_pos_noise_m ** 2
        if _isfinite(pos_var_m2) and pos_var_m2 > r:
            r = pos_var_m2
        t_m = t_us - self._ev_delay_us
        T = self._delay(t_m)
        now = self._t_us
        if use_hpos and _isfinite(x + y_):
            if not self._h_init:
                self._reset_horizontal(x, y_, 0.0, 0.0)
                self._h_init = True
                self._h_aid_us = now
            else:
                ok = True
                for i, zi in ((0, x), (1, y_)):
                    pm, _ = self._state_at(t_m)
                    ok = self._scalar(((i, 1.0), (3 + i, -T)), r, zi - pm[i]) and ok
                if ok:
                    self._h_aid_us = now
                else:
                    self.ev_rejects += 1
        if use_vpos and _isfinite(z):
            pm, _ = self._state_at(t_m)
            if not self._v_init:
                self._p[2] = z
                self._reset_state_cov(2, r)
                self._v_init = True
                self._v_aid_us = now
            elif self._scalar(((2, 1.0), (5, -T)), r, z - pm[2]):
                self._v_aid_us = now
            else:
                self.ev_rejects += 1
        if use_yaw and _isfinite(yaw_rad):
            if not self._yaw_aligned:
                self._yaw_reset(_wrap(yaw_rad - _euler(self._q)[2]), cfg.ev_yaw_noise_rad ** 2)
            elif not self._yaw_obs(_wrap(yaw_rad - _euler(self._q)[2]), cfg.ev_yaw_noise_rad ** 2):
                self.ev_rejects += 1

    def fuse_zero_velocity(self, noise_m_s: float = 0.05) -> bool:
        """The vehicle is known to be at rest (disarmed on the ground): velocity 0 (PX4's zero
        velocity update). It pins the height and the tilt while the baro offset and the biases
        settle. Gated like any aid: a vehicle carried by hand is not pinned."""
        if self._t_us < 0:
            return False
        r = noise_m_s * noise_m_s
        ok = True
        for i in (3, 4, 5):
            ok = self._scalar(((i, 1.0),), r, -self._v[i - 3]) and ok
        return ok

    def _fuse_fake_position(self) -> None:
        """No horizontal aid: hold the last position (keeps velocity and tilt bounded)."""
        if self._fake_pos is None:
            self._fake_pos = (self._p[0], self._p[1])
        r = self.cfg.fake_pos_noise_m ** 2
        for i in (0, 1):
            ph, s = self._innov(((i, 1.0),), r)
            self._update(ph, s, self._fake_pos[i] - self._p[i])


# ---------------------------------------------------------------------- small helpers (no frames import:
# the lib is self-contained and these are the hot-path variants)


def _q_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _euler(q: Quat) -> Vec3:
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _mag_heading(q_tilt: Quat, mag: Vec3) -> float | None:
    """Magnetic heading of a body whose roll/pitch are ``q_tilt``: ``atan2(-h_y, h_x)`` with the
    field levelled into the heading frame."""
    R = _rot(q_tilt)
    mx, my, mz = mag
    hx = R[0] * mx + R[1] * my + R[2] * mz
    hy = R[3] * mx + R[4] * my + R[5] * mz
    if hx == 0.0 and hy == 0.0:
        return None
    return math.atan2(-hy, hx)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


ESTIMATORS: dict[str, type[Eskf]] = {"eskf": Eskf}
"""Strategy registry of the combined estimator. Add an entry to add a strategy."""
