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

The nominal state above runs every IMU sample (~3.5 us). The covariance is propagated at
``pred_rate_hz`` (default 100 Hz, as EKF2 runs its filter at a lower rate than the IMU), ``P <- F
P F^T + Q``. P is stored packed (its upper triangle, :mod:`mavfc.lib.eskf_math`), and the
propagation is generated straight-line code (:mod:`mavfc.lib.eskf_codegen` writes
:mod:`mavfc.lib.eskf_prop`) that computes only what differs from P: rows 0-8 of ``F P`` (the only
rows of F that differ from I) and one triangle of the 0-8 block, ~460 multiply-adds. Everything is
plain floats (numpy is not a run-time dependency of mavfc, the Pi install); it is also faster
than numpy's ``F @ P @ F.T`` for this 16 x 16 step (``tests/lib/test_lib_eskf.py::test_cost``
with ``-s`` prints both), and the test checks it against that.

**Measurements** (scalar, sequential; sparse rows ``H`` as ``((index, value), ...)``):
GPS position and velocity, GPS altitude (weighted low: it only steers the baro offset), baro
height, magnetometer heading (tilt-compensated, declination applied by the caller), vision
position, velocity and yaw, downward range over flat ground (:mod:`mavfc.lib.eskf_range`).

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

from mavfc.lib.eskf_aids import _P_MIN, EskfAids
from mavfc.lib.eskf_math import (  # noqa: F401  (re-exported for tests and callers)
    DIAG,
    ROW,
    Quat,
    Vec3,
    _diag_packed,
    _euler,
    _mag_heading,
    _q_from_euler,
    _rot,
    _wrap,
    get_diag,
    pack,
    propagate_covariance,
    unpack,
)
from mavfc.lib.eskf_math import N_STATES as _N
from mavfc.lib.eskf_prop import downdate
from mavfc.lib.eskf_state import EskfConfig  # noqa: F401  (re-exported: its home for callers)

_G = 9.80665
_isfinite = math.isfinite
_sqrt = math.sqrt
_DT_MAX_S = 0.05
_HISTORY_MARGIN_US = 150_000
# initial 1-sigma uncertainties
_INIT_POS = 0.5
_INIT_VEL = 0.3
_INIT_TILT = 0.05  # rad (the first accelerometer sample levels it)
_INIT_YAW = 0.5  # rad (0.05 with a magnetometer)


class Eskf(EskfAids):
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
        self._rng_delay_us = int(round(max(0.0, cfg.rng_delay_s) * 1e6))
        self._keep_us = max(self._gps_delay_us, self._ev_delay_us, self._rng_delay_us) + _HISTORY_MARGIN_US
        self._pred_us = int(1e6 / max(1.0, cfg.pred_rate_hz))
        self._gate2 = cfg.gate_sigma ** 2
        self._reset_us = int(cfg.reset_timeout_s * 1e6)
        self._noaid_us = int(cfg.noaid_timeout_s * 1e6)
        # squared process-noise densities, for the covariance step (times T there)
        self._noise2 = (cfg.accel_noise ** 2, cfg.accel_noise_z ** 2, cfg.gyro_noise ** 2, cfg.gyro_bias_noise ** 2,
                        cfg.accel_bias_noise ** 2, cfg.baro_bias_noise ** 2)

    def reset(self) -> None:
        """Back to uninitialised (boot), counters cleared."""
        self._restart()
        self.gps_pos_rejects = self.gps_vel_rejects = self.gps_alt_rejects = 0
        self.baro_rejects = self.heading_rejects = self.ev_rejects = 0
        self.xy_resets = self.baro_rerefs = 0
        # every jump of the position state, with its size (PX4's xy/z_reset_counter and delta)
        self.xy_reset_counter = self.z_reset_counter = 0
        self.xy_reset_delta: tuple[float, float] = (0.0, 0.0)
        self.z_reset_delta = 0.0
        self.rng_rejects = self.rng_redatums = self.rng_tilt_skips = 0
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
        # the covariance, packed (upper triangle, see mavfc.lib.eskf_math): ``P`` gives the full matrix
        self._Pk = _diag_packed([_INIT_POS ** 2] * 3 + [_INIT_VEL ** 2] * 3 + [_INIT_TILT ** 2] * 2
                                + [_INIT_YAW ** 2] + [self.cfg.gyro_bias_init ** 2] * 3
                                + [self.cfg.accel_bias_init ** 2] * 3 + [1.0])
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
        self._baro_acc: list = [0, 0.0, 0.0, 0]
        self._mag_acc: list = [0, 0.0, 0]
        self._yaw_aligned = False
        self._range_restart()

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

    def set_origin_alt(self, alt_amsl_m: float) -> None:
        """The local origin's altitude given from outside (SET_GPS_GLOBAL_ORIGIN, flight without
        GPS): ``z = 0`` is at ``alt_amsl_m``; a GPS altitude fused later is referred to it."""
        self._ref_alt = alt_amsl_m

    @property
    def xy_valid(self) -> bool:
        return self._h_init and self._t_us - self._h_aid_us <= self._noaid_us

    @property
    def z_valid(self) -> bool:
        return self._v_init and self._t_us - self._v_aid_us <= self._noaid_us

    @property
    def eph_m(self) -> float:
        """1-sigma horizontal position accuracy, PX4's ``eph`` (the larger horizontal axis)."""
        Pk = self._Pk
        return math.sqrt(max(Pk[DIAG[0]], Pk[DIAG[1]]))

    @property
    def epv_m(self) -> float:
        return math.sqrt(self._Pk[DIAG[2]])

    def variances(self) -> list[float]:
        return list(get_diag(self._Pk))

    @property
    def P(self) -> tuple[tuple[float, ...], ...]:
        """The covariance as a full 16 x 16 matrix (a read-only copy: the filter keeps it packed)."""
        Pk = self._Pk
        return tuple(r(Pk) for r in ROW)

    def set_variance(self, i: int, var: float) -> None:
        """Set the variance of state ``i`` (its correlations kept), e.g. a prior before the start."""
        self._Pk[DIAG[i]] = var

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
                self._Pk[DIAG[8]] = 0.05 ** 2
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
        R0, R1, R2, R3, R4, R5, R6, R7, R8 = self._R
        sx = R0 * fx + R1 * fy + R2 * fz
        sy = R3 * fx + R4 * fy + R5 * fz
        sz = R6 * fx + R7 * fy + R8 * fz
        azn = sz + _G
        p, v = self._p, self._v
        v0, v1, v2 = v
        h2 = 0.5 * dt * dt
        p0 = p[0] + (v0 * dt + sx * h2)
        p1 = p[1] + (v1 * dt + sy * h2)
        p2 = p[2] + (v2 * dt + azn * h2)
        p[0], p[1], p[2] = p0, p1, p2
        v0 += sx * dt
        v1 += sy * dt
        v2 += azn * dt
        v[0], v[1], v[2] = v0, v1, v2
        # q <- q (x) Exp(w dt), second-order accurate for the small rotations of one sample
        hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
        c = 1.0 - 0.5 * (hx * hx + hy * hy + hz * hz)
        q0, q1, q2, q3 = self._q
        n0 = q0 * c - q1 * hx - q2 * hy - q3 * hz
        n1 = q0 * hx + q1 * c + q2 * hz - q3 * hy
        n2 = q0 * hy - q1 * hz + q2 * c + q3 * hx
        n3 = q0 * hz + q1 * hy - q2 * hx + q3 * c
        inv = 1.0 / _sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
        w, x, y, z = n0 * inv, n1 * inv, n2 * inv, n3 * inv
        self._q = (w, x, y, z)
        # _rot inlined (once per sample): the rotation of the new attitude, for the next sample
        self._R = (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                   2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                   2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
        self._rates = (wx, wy, wz)
        self._acc = (sx, sy, azn)
        self._s = (sx, sy, sz)
        sa = self._sacc
        sa[0] += sx * dt
        sa[1] += sy * dt
        sa[2] += sz * dt
        self._tacc += dt
        # _push_history inlined: the delayed-state history gets this sample
        ht = self._hist_t
        ht.append(t_us)
        self._hist.append(((t_us - self._t0_us) * 1e-6, (p0, p1, p2), (v0, v1, v2), self._S1, self._S2))
        if ht[0] < t_us - self._keep_us - 100_000 and len(ht) > 64:
            self._trim_history()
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
        if not _isfinite(p0 + p1 + p2 + v0 + v1 + v2 + n0):
            self.divergences += 1
            self._restart()

    def _predict_covariance(self) -> None:
        T = self._tacc
        if T <= 0.0:
            return
        inv = 1.0 / T
        sa = self._sacc
        s = (sa[0] * inv, sa[1] * inv, sa[2] * inv)
        nv, nvz, nt, ng, na, nc = self._noise2
        qv, qvz, qt, qg, qa, qc = nv * T, nvz * T, nt * T, ng * T, na * T, nc * T
        k = T * T / 3.0
        qpv = qv * k
        self._Pk = propagate_covariance(self._Pk, T, s, self._R, [qpv, qpv, qvz * k, qv, qv, qvz, qt, qt, qt,
                                                              qg, qg, qg, qa, qa, qa, qc])
        self._sacc = [0.0, 0.0, 0.0]
        self._tacc = 0.0

    # ------------------------------------------------------------------ history (delay compensation)
    def _push_history(self) -> None:
        self._hist_t.append(self._t_us)
        self._hist.append(((self._t_us - self._t0_us) * 1e-6, self.position, self.velocity, self._S1, self._S2))

    def _trim_history(self) -> None:
        ht, h = self._hist_t, self._hist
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
        """``P H^T`` and ``S = H P H^T + r`` for a sparse row (rows of P gathered from the packed
        form; the sums in the same order as ever)."""
        Pk = self._Pk
        n = len(H)
        if n == 1:
            i, h = H[0]
            row = ROW[i](Pk)
            ph = list(row) if h == 1.0 else [h * x for x in row]
            return ph, h * ph[i] + r
        if n == 2:
            (i, h), (j, g) = H
            ph = [h * a + g * b for a, b in zip(ROW[i](Pk), ROW[j](Pk))]
            return ph, h * ph[i] + g * ph[j] + r
        if n == 3:
            (i, h), (j, g), (k, f) = H
            ph = [h * a + g * b + f * c for a, b, c in zip(ROW[i](Pk), ROW[j](Pk), ROW[k](Pk))]
            return ph, h * ph[i] + g * ph[j] + f * ph[k] + r
        if n == 6:  # a delayed velocity row (_vel_row)
            (i0, h0), (i1, h1), (i2, h2), (i3, h3), (i4, h4), (i5, h5) = H
            ph = [h0 * a + h1 * b + h2 * c + h3 * d + h4 * e + h5 * f for a, b, c, d, e, f in
                  zip(ROW[i0](Pk), ROW[i1](Pk), ROW[i2](Pk), ROW[i3](Pk), ROW[i4](Pk), ROW[i5](Pk))]
        else:
            ph = [0.0] * _N
            for i, h in H:
                ph = [a + h * b for a, b in zip(ph, ROW[i](Pk))]
        return ph, sum(h * ph[i] for i, h in H) + r

    def _update(self, ph: list[float], s: float, y: float) -> None:
        """Apply ``K = P H^T / S`` with innovation ``y``: covariance, then inject into the nominal state.

        ``P -= (P H^T)(P H^T)^T / S`` as ``u u^T`` with ``u = P H^T / sqrt(S)`` (exactly
        symmetric), on the packed triangle, written out (:func:`mavfc.lib.eskf_prop.downdate`).
        The variances are floored at ``_P_MIN`` against rounding."""
        inv = 1.0 / s
        Pk = downdate(self._Pk, ph, _sqrt(inv))
        if min(get_diag(Pk)) < _P_MIN:
            for i in DIAG:
                if Pk[i] < _P_MIN:
                    Pk[i] = _P_MIN
        self._Pk = Pk
        self._inject(ph, y * inv)

    def _inject(self, dx: list[float], k: float = 1.0) -> None:
        """Add the error-state correction ``k dx`` to the nominal state (``_update`` passes ``P H^T``
        and ``y / S``, so the gain vector is never built)."""
        d0, d1, d2, e0, e1, e2, ex, ey, ez, g0, g1, g2, a0, a1, a2, dc = dx
        if k != 1.0:
            d0, d1, d2, e0, e1, e2 = k * d0, k * d1, k * d2, k * e0, k * e1, k * e2
            ex, ey, ez, g0, g1, g2 = k * ex, k * ey, k * ez, k * g0, k * g1, k * g2
            a0, a1, a2, dc = k * a0, k * a1, k * a2, k * dc
        p, v = self._p, self._v
        p[0] += d0
        p[1] += d1
        p[2] += d2
        v[0] += e0
        v[1] += e1
        v[2] += e2
        ts = (self._t_us - self._t0_us) * 1e-6
        S1, S2 = self._S1, self._S2
        self._S1 = (S1[0] + d0 - ts * e0, S1[1] + d1 - ts * e1, S1[2] + d2 - ts * e2)
        self._S2 = (S2[0] + e0, S2[1] + e1, S2[2] + e2)
        if ex or ey or ez:  # q <- Exp(dtheta) (x) q (world-frame error)
            q0, q1, q2, q3 = self._q
            hx, hy, hz = 0.5 * ex, 0.5 * ey, 0.5 * ez
            n0 = q0 - hx * q1 - hy * q2 - hz * q3
            n1 = q1 + hx * q0 + hy * q3 - hz * q2
            n2 = q2 - hx * q3 + hy * q0 + hz * q1
            n3 = q3 + hx * q2 - hy * q1 + hz * q0
            inv = 1.0 / _sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
            w, x, y, z = n0 * inv, n1 * inv, n2 * inv, n3 * inv
            self._q = (w, x, y, z)
            self._R = (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  # _rot inlined
                       2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                       2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
        bg, ba = self._bg, self._ba
        bg[0] += g0
        bg[1] += g1
        bg[2] += g2
        ba[0] += a0
        ba[1] += a1
        ba[2] += a2
        self._c += dc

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
ESTIMATORS: dict[str, type[Eskf]] = {"eskf": Eskf}
"""Strategy registry of the combined estimator. Add an entry to add a strategy."""
