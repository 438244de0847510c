"""Madgwick gradient-descent AHRS (IMU and MARG variants), plain floats, NED/FRD.

A port of Madgwick's reference C implementation (``MadgwickAHRS.c``, 2011) with the gyro-bias
drift compensation of his MARG report (2010, section 3.4 "zeta"), accelerometer
linear-acceleration compensation (as PX4's ``attitude_estimator_q``) and an accelerometer norm
gate. The attitude ``q`` is Hamilton ``(w, x, y, z)`` rotating body FRD -> world NED.

**Frames: deriving the objective function.** Write ``R`` for the body->world rotation of ``q``.
The reference code minimises ``f(q) = R^T d - a_hat`` with ``d = (0, 0, 1)`` and ``a_hat`` the
normalised accelerometer: its accelerometer reads +1 g along the world "up" axis z. Our
accelerometer reads *specific force*: at rest ``a = R^T (0, 0, -g)`` in FRD (level: ``(0, 0,
-9.81)``), because gravity in NED is ``(0, 0, +g)`` and a resting accelerometer feels the support
force pushing up, -z. The NED objective is therefore ``f(q) = R^T (0, 0, -1) - a_hat``, which is
``-(R^T (0, 0, 1) - (-a_hat))``. ``f`` and ``-f`` have the same squared norm and so the same
gradient: the NED filter **is the reference algorithm fed with the negated accelerometer**. The
quaternion kinematics ``q_dot = q (x) (0, w) / 2`` and the magnetometer part need no change: the
reference's earth field ``b = (b_x, 0, b_z)`` only assumes world x points to magnetic north in
the horizontal plane, which NED does, and it takes ``b_z`` (positive = down in NED) as measured.

**One deliberate deviation from the C code (MARG).** The C code sets ``_2bx = sqrt(hx^2 + hy^2)``
and ``_2bz = h_z`` and then uses them where the paper's equations have ``2 b_x`` and ``2 b_z``:
its reference field is *half* the measured one. The minimiser is the same, but the residual at
the true attitude is then ``m_hat / 2`` instead of 0, so the (normalised) gradient near the
optimum points mostly along ``q`` and is thrown away by the renormalisation: the correction
gain collapses. Measured: a 115 deg heading error was still 3 deg off after 40 s (and the tilt
wandered by up to 9 deg meanwhile); with the paper's ``2 b`` it is within 1 deg in 12 s and
converges exactly. This port uses the paper's equations (``_2bx = 2 |h_xy|``, ``_2bz = 2 h_z``).
The IMU variant is the C code exactly. As with any Madgwick MARG, the magnetometer term also acts
on roll/pitch, so a large heading error (or a magnetic disturbance) tilts the estimate while it
is being corrected; start with :meth:`Madgwick.init_from_accel` *with* the magnetometer.

**Gyro bias.** The normalised gradient step ``s_hat`` corresponds to the angular-rate error
``w_err = 2 q* (x) s_hat`` (body frame). The filter corrects at ``-beta`` times it, so a constant
gyro bias ``b`` is balanced by a persistent ``w_err`` along ``b``; integrating ``bias += zeta
w_err dt`` and subtracting the bias from the gyro drives it to zero. The report wrote this for
MARG; the same step works for the IMU variant because it only needs the gradient, except that
the bias component about the gravity axis (yaw when level) is unobservable there and stays put.
Note: the normalised gradient makes the correction sliding-mode-like (constant magnitude
``beta``); without sensor noise a bias smaller than ``2 beta`` leaves only an O(beta dt) offset.
With real accelerometer noise the gradient direction is randomised near the optimum, the
correction becomes effectively proportional and an uncompensated bias leaves an offset of order
``bias * noise / beta`` -- the offset the bias estimate removes (``tests/lib/test_lib_madgwick.py``
shows both with MPU-6050 noise).

**Linear-acceleration compensation.** In accelerated flight the accelerometer measures
``R^T (a_lin - g)``: a coordinated turn or a horizontal acceleration pulls the estimate towards
the thrust axis. Given a world-frame acceleration estimate ``a_lin`` (NED, from the position
estimator), ``R^T a_lin`` (current estimate of R) is subtracted from the measurement before the
correction step. **Norm gate**: when ``| |a| - g | > accel_reject_frac * g`` (after compensation)
the accelerometer is not trusted and the step is gyro-only (0 or inf disables the gate). Inputs
are in SI units (m/s^2, rad/s, any unit for the magnetometer: it is normalised).

Cost (timeit best-of-5, CPython 3.11 on the dev VM; ``tests/lib/test_lib_madgwick.py::
test_cost_per_call`` prints it with ``-s``): ``update_imu`` ~1.5 us (bias estimation off),
~1.8 us (on), ~2.0 us with acceleration compensation; ``update_marg`` ~2.6 / ~3.0 us. The
machine is noisy (+-40 %); the perf anchors measured a plain float port at 3.0 / 7.0 us.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

from mavfc.frames import GRAVITY_M_S2, Quat, Vec3, q_from_euler, q_normalize, q_rotate

__all__ = ["AHRS_FILTERS", "Ahrs", "Madgwick"]

_INF = math.inf
_sqrt = math.sqrt
_isfinite = math.isfinite
_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_G = GRAVITY_M_S2
# A gradient below 1e-12 is round-off at the optimum: normalising it would turn noise into a
# full-size beta step in a random direction, so the correction is skipped (the reference code
# only skips an exact zero).
_GRAD_EPS2 = 1e-24


@runtime_checkable
class Ahrs(Protocol):
    """What the AHRS module needs from an attitude filter."""

    def update_imu(self, gyro: Vec3, accel: Vec3, dt: float, accel_comp_ned: Vec3 = _ZERO3) -> Quat: ...

    def update_marg(self, gyro: Vec3, accel: Vec3, mag: Vec3, dt: float,
                    accel_comp_ned: Vec3 = _ZERO3) -> Quat: ...

    @property
    def q(self) -> Quat: ...

    rates: Vec3  # bias-corrected body rates of the last update (read-only)

    @property
    def gyro_bias(self) -> Vec3: ...


class Madgwick:
    """Madgwick AHRS. ``beta``: gradient-step gain (rad/s, the reference default 0.1); ``zeta``:
    gyro-bias gain (1/s, 0 = no bias estimation); ``q0``: initial attitude (normalised);
    ``accel_reject_frac``: accelerometer norm gate (fraction of g; 0 or inf = off)."""

    __slots__ = ("_beta", "_zeta", "_q", "_bias", "rates", "_lo2", "_hi2", "_reject_frac",
                 "_accel_used", "_mag_in", "_mag_n2", "_mag_unit")

    def __init__(self, beta: float = 0.1, zeta: float = 0.0, q0: Quat = (1.0, 0.0, 0.0, 0.0),
                 accel_reject_frac: float = 0.25) -> None:
        self._beta = 0.0
        self._zeta = 0.0
        self.set_gains(beta, zeta)
        self._q: Quat = q_normalize(tuple(float(v) for v in q0))  # type: ignore[arg-type]
        self._bias: Vec3 = _ZERO3
        #: Bias-corrected body rates of the last update (rad/s, FRD). Read-only by contract: a
        #: plain attribute rather than a property because the AHRS reads it every IMU sample.
        self.rates: Vec3 = _ZERO3
        self._lo2 = 0.0
        self._hi2 = _INF
        self._reject_frac = 0.0
        self._accel_used = False
        self.set_accel_reject(accel_reject_frac)
        # The last magnetometer vector seen by update_marg, its squared norm and its unit vector:
        # the magnetometer samples at a fifth of the gyro rate, so four updates in five reuse
        # them (same tuple object, hence the same values) instead of normalising again. Only a
        # tuple is kept: it cannot change in place.
        self._mag_in: Vec3 | None = None
        self._mag_n2 = 0.0
        self._mag_unit: Vec3 = _ZERO3

    # ------------------------------------------------------------------ configuration

    def set_gains(self, beta: float, zeta: float) -> None:
        b = float(beta)
        z = float(zeta)
        if not (b >= 0.0 and z >= 0.0 and _isfinite(b) and _isfinite(z)):
            raise ValueError(f"beta and zeta must be finite and >= 0, got {beta!r}, {zeta!r}")
        self._beta = b
        self._zeta = z

    def set_accel_reject(self, frac: float) -> None:
        """Skip the accelerometer step when ``| |a| - g | > frac * g``; 0, NaN or inf = never."""
        f = float(frac)
        self._reject_frac = f if 0.0 < f < _INF else 0.0
        if self._reject_frac > 0.0:
            lo = max(0.0, 1.0 - f) * _G
            self._lo2 = lo * lo
            hi = (1.0 + f) * _G
            self._hi2 = hi * hi
        else:
            self._lo2 = 0.0
            self._hi2 = _INF

    def set_gyro_bias(self, bias: Vec3) -> None:
        """Seed the bias estimate (e.g. from a ground calibration)."""
        bx, by, bz = (float(v) for v in bias)
        if not _isfinite(bx + by + bz):
            raise ValueError(f"gyro bias must be finite, got {bias!r}")
        self._bias = (bx, by, bz)

    def reset(self, q0: Quat = (1.0, 0.0, 0.0, 0.0)) -> None:
        """Restart at ``q0`` with zero bias estimate."""
        self._q = q_normalize(q0)
        self._bias = _ZERO3
        self.rates = _ZERO3

    def init_from_accel(self, accel: Vec3, mag: Vec3 | None = None) -> None:
        """Align at once from one accelerometer (and magnetometer) sample, vehicle at rest.

        Roll and pitch from gravity: at rest ``a = -g (-sin(pitch), sin(roll) cos(pitch),
        cos(roll) cos(pitch))``, so ``roll = atan2(-a_y, -a_z)`` and ``pitch = atan2(a_x,
        hypot(a_y, a_z))``. Yaw from the magnetometer de-rotated into the heading frame
        (``yaw = atan2(-m_y, m_x)`` there, i.e. relative to magnetic north); without a magnetometer
        the current yaw estimate is kept. The gyro-bias estimate is kept. A zero or non-finite
        accelerometer leaves the attitude unchanged (returns without error).
        """
        ax, ay, az = accel
        n = _sqrt(ax * ax + ay * ay + az * az)
        if not 0.0 < n < _INF:
            return
        roll = math.atan2(-ay, -az)
        pitch = math.atan2(ax, _sqrt(ay * ay + az * az))
        w, x, y, z = self._q
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        if mag is not None:
            mn = _sqrt(mag[0] * mag[0] + mag[1] * mag[1] + mag[2] * mag[2])
            if 0.0 < mn < _INF:
                hx, hy, _ = q_rotate(q_from_euler(roll, pitch, 0.0), mag)
                if hx != 0.0 or hy != 0.0:
                    yaw = math.atan2(-hy, hx)
        self._q = q_from_euler(roll, pitch, yaw)

    # ------------------------------------------------------------------ state

    @property
    def q(self) -> Quat:
        return self._q

    @q.setter
    def q(self, q: Quat) -> None:
        """Hand an attitude over (bumpless strategy swap); normalised, bias estimate kept."""
        self._q = q_normalize(tuple(float(v) for v in q))  # type: ignore[arg-type]

    @property
    def gyro_bias(self) -> Vec3:
        return self._bias

    @property
    def beta(self) -> float:
        return self._beta

    @property
    def zeta(self) -> float:
        return self._zeta

    @property
    def accel_used(self) -> bool:
        """Whether the last update applied an accelerometer correction (False = gated/gyro-only)."""
        return self._accel_used

    # ------------------------------------------------------------------ updates

    def update_imu(self, gyro: Vec3, accel: Vec3, dt: float, accel_comp_ned: Vec3 = _ZERO3) -> Quat:
        """Gyro + accelerometer step. ``accel``: specific force, FRD, m/s^2 (level: (0, 0, -g)).
        Returns the attitude (:attr:`q`): the AHRS module publishes it without a second lookup."""
        if not 0.0 < dt < _INF:
            return self._q
        gx, gy, gz = gyro
        if not _isfinite(gx + gy + gz):
            return self._q
        q0, q1, q2, q3 = self._q
        bx, by, bz = self._bias
        ax, ay, az = accel
        cx, cy, cz = accel_comp_ned
        if cx or cy or cz:
            # subtract R^T a_lin: the linear acceleration seen in the body frame
            tx = 2.0 * (q2 * cz - q3 * cy)
            ty = 2.0 * (q3 * cx - q1 * cz)
            tz = 2.0 * (q1 * cy - q2 * cx)
            # q_rotate with the conjugate (w, -x, -y, -z)
            ax -= cx - q0 * tx + (q2 * tz - q3 * ty)
            ay -= cy - q0 * ty + (q3 * tx - q1 * tz)
            az -= cz - q0 * tz + (q1 * ty - q2 * tx)
        n2 = ax * ax + ay * ay + az * az
        used = False
        if self._lo2 < n2 < self._hi2 and self._beta > 0.0:
            inv = -1.0 / _sqrt(n2)  # negate: NED specific force -> reference "up" convention
            ax *= inv
            ay *= inv
            az *= inv
            _2q0 = 2.0 * q0
            _2q1 = 2.0 * q1
            _2q2 = 2.0 * q2
            _2q3 = 2.0 * q3
            _4q0 = 4.0 * q0
            _4q1 = 4.0 * q1
            _4q2 = 4.0 * q2
            _8q1 = 8.0 * q1
            _8q2 = 8.0 * q2
            q0q0 = q0 * q0
            q1q1 = q1 * q1
            q2q2 = q2 * q2
            q3q3 = q3 * q3
            s0 = _4q0 * q2q2 + _2q2 * ax + _4q0 * q1q1 - _2q1 * ay
            s1 = (_4q1 * q3q3 - _2q3 * ax + 4.0 * q0q0 * q1 - _2q0 * ay - _4q1 + _8q1 * q1q1
                  + _8q1 * q2q2 + _4q1 * az)
            s2 = (4.0 * q0q0 * q2 + _2q0 * ax + _4q2 * q3q3 - _2q3 * ay - _4q2 + _8q2 * q1q1
                  + _8q2 * q2q2 + _4q2 * az)
            s3 = 4.0 * q1q1 * q3 - _2q1 * ax + 4.0 * q2q2 * q3 - _2q2 * ay
            sn = s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3
            if sn > _GRAD_EPS2:
                used = True
                inv = 1.0 / _sqrt(sn)
                s0 *= inv
                s1 *= inv
                s2 *= inv
                s3 *= inv
                zeta = self._zeta
                if zeta > 0.0:
                    # w_err = 2 q* (x) s_hat (imaginary part), integrated into the bias
                    k = 2.0 * zeta * dt
                    bx += k * (q0 * s1 - q1 * s0 - q2 * s3 + q3 * s2)
                    by += k * (q0 * s2 + q1 * s3 - q2 * s0 - q3 * s1)
                    bz += k * (q0 * s3 - q1 * s2 + q2 * s1 - q3 * s0)
                    self._bias = (bx, by, bz)
        gx -= bx
        gy -= by
        gz -= bz
        d0 = 0.5 * (-q1 * gx - q2 * gy - q3 * gz)
        d1 = 0.5 * (q0 * gx + q2 * gz - q3 * gy)
        d2 = 0.5 * (q0 * gy - q1 * gz + q3 * gx)
        d3 = 0.5 * (q0 * gz + q1 * gy - q2 * gx)
        if used:
            beta = self._beta
            d0 -= beta * s0
            d1 -= beta * s1
            d2 -= beta * s2
            d3 -= beta * s3
        q0 += d0 * dt
        q1 += d1 * dt
        q2 += d2 * dt
        q3 += d3 * dt
        inv = 1.0 / _sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q = self._q = (q0 * inv, q1 * inv, q2 * inv, q3 * inv)
        self.rates = (gx, gy, gz)
        self._accel_used = used
        return q

    def update_marg(self, gyro: Vec3, accel: Vec3, mag: Vec3, dt: float,
                    accel_comp_ned: Vec3 = _ZERO3) -> Quat:
        """Gyro + accelerometer + magnetometer step. Falls back to :meth:`update_imu` when the
        magnetometer is zero or non-finite, and is gyro-only when the accelerometer is gated.
        Returns the attitude, as :meth:`update_imu`."""
        if mag is self._mag_in:  # the same sample as last time (mag is slower than the gyro)
            mn2 = self._mag_n2
        else:
            mx, my, mz = mag
            mn2 = mx * mx + my * my + mz * mz
            if 0.0 < mn2 < _INF:
                inv = 1.0 / _sqrt(mn2)
                self._mag_unit = (mx * inv, my * inv, mz * inv)
            self._mag_in = mag if type(mag) is tuple else None  # a list could change in place
            self._mag_n2 = mn2
        if not 0.0 < mn2 < _INF:
            return self.update_imu(gyro, accel, dt, accel_comp_ned)
        if not 0.0 < dt < _INF:
            return self._q
        gx, gy, gz = gyro
        if not _isfinite(gx + gy + gz):
            return self._q
        q0, q1, q2, q3 = self._q
        bx_, by_, bz_ = self._bias
        ax, ay, az = accel
        cx, cy, cz = accel_comp_ned
        if cx or cy or cz:
            tx = 2.0 * (q2 * cz - q3 * cy)
            ty = 2.0 * (q3 * cx - q1 * cz)
            tz = 2.0 * (q1 * cy - q2 * cx)
            ax -= cx - q0 * tx + (q2 * tz - q3 * ty)
            ay -= cy - q0 * ty + (q3 * tx - q1 * tz)
            az -= cz - q0 * tz + (q1 * ty - q2 * tx)
        n2 = ax * ax + ay * ay + az * az
        used = False
        if self._lo2 < n2 < self._hi2 and self._beta > 0.0:
            inv = -1.0 / _sqrt(n2)  # negate: NED specific force -> reference "up" convention
            ax *= inv
            ay *= inv
            az *= inv
            mx, my, mz = self._mag_unit
            # Products shared by several terms are formed once. Each is the very same float
            # operation the expanded formula performs (``2.0 * q0 * mx`` is ``(2.0 * q0) * mx``;
            # ``-a * b + c`` is ``c - a * b`` exactly in IEEE arithmetic), so the result is
            # bit-identical to the reference expression, with ~20 operations less per update.
            _2q0 = 2.0 * q0
            _2q1 = 2.0 * q1
            _2q2 = 2.0 * q2
            _2q3 = 2.0 * q3
            _2q0mx = _2q0 * mx
            _2q0my = _2q0 * my
            _2q0mz = _2q0 * mz
            _2q1mx = _2q1 * mx
            _2q0q2 = _2q0 * q2
            _2q2q3 = _2q2 * q3
            q0q0 = q0 * q0
            q0q1 = q0 * q1
            q0q2 = q0 * q2
            q0q3 = q0 * q3
            q1q1 = q1 * q1
            q1q2 = q1 * q2
            q1q3 = q1 * q3
            q2q2 = q2 * q2
            q2q3 = q2 * q3
            q3q3 = q3 * q3
            # reference direction of the earth's field: h = R m, b = (|h_xy|, 0, h_z)
            hx = (mx * q0q0 - _2q0my * q3 + _2q0mz * q2 + mx * q1q1 + _2q1 * my * q2 + _2q1 * mz * q3
                  - mx * q2q2 - mx * q3q3)
            hy = (_2q0mx * q3 + my * q0q0 - _2q0mz * q1 + _2q1mx * q2 - my * q1q1 + my * q2q2
                  + _2q2 * mz * q3 - my * q3q3)
            _2bx = 2.0 * _sqrt(hx * hx + hy * hy)
            _2bz = 2.0 * (-_2q0mx * q2 + _2q0my * q1 + mz * q0q0 + _2q1mx * q3 - mz * q1q1 + _2q2 * my * q3
                          - mz * q2q2 + mz * q3q3)
            _4bx = 2.0 * _2bx
            _4bz = 2.0 * _2bz
            # objective residuals shared by the four gradient components
            fg0 = 2.0 * q1q3 - _2q0q2 - ax
            fg1 = 2.0 * q0q1 + _2q2q3 - ay
            fg2 = 1.0 - 2.0 * q1q1 - 2.0 * q2q2 - az
            fb0 = _2bx * (0.5 - q2q2 - q3q3) + _2bz * (q1q3 - q0q2) - mx
            fb1 = _2bx * (q1q2 - q0q3) + _2bz * (q0q1 + q2q3) - my
            fb2 = _2bx * (q0q2 + q1q3) + _2bz * (0.5 - q1q1 - q2q2) - mz
            bxq0 = _2bx * q0
            bxq1 = _2bx * q1
            bxq2 = _2bx * q2
            bxq3 = _2bx * q3
            bzq0 = _2bz * q0
            bzq1 = _2bz * q1
            bzq2 = _2bz * q2
            bzq3 = _2bz * q3
            s0 = (_2q1 * fg1 - _2q2 * fg0 - bzq2 * fb0 + (bzq1 - bxq3) * fb1
                  + bxq2 * fb2)
            s1 = (_2q3 * fg0 + _2q0 * fg1 - 4.0 * q1 * fg2 + bzq3 * fb0
                  + (bxq2 + bzq0) * fb1 + (bxq3 - _4bz * q1) * fb2)
            s2 = (_2q3 * fg1 - _2q0 * fg0 - 4.0 * q2 * fg2 + (-_4bx * q2 - bzq0) * fb0
                  + (bxq1 + bzq3) * fb1 + (bxq0 - _4bz * q2) * fb2)
            s3 = (_2q1 * fg0 + _2q2 * fg1 + (bzq1 - _4bx * q3) * fb0
                  + (bzq2 - bxq0) * fb1 + bxq1 * fb2)
            sn = s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3
            if sn > _GRAD_EPS2:
                used = True
                inv = 1.0 / _sqrt(sn)
                s0 *= inv
                s1 *= inv
                s2 *= inv
                s3 *= inv
                zeta = self._zeta
                if zeta > 0.0:
                    k = 2.0 * zeta * dt
                    bx_ += k * (q0 * s1 - q1 * s0 - q2 * s3 + q3 * s2)
                    by_ += k * (q0 * s2 + q1 * s3 - q2 * s0 - q3 * s1)
                    bz_ += k * (q0 * s3 - q1 * s2 + q2 * s1 - q3 * s0)
                    self._bias = (bx_, by_, bz_)
        gx -= bx_
        gy -= by_
        gz -= bz_
        d0 = 0.5 * (-q1 * gx - q2 * gy - q3 * gz)
        d1 = 0.5 * (q0 * gx + q2 * gz - q3 * gy)
        d2 = 0.5 * (q0 * gy - q1 * gz + q3 * gx)
        d3 = 0.5 * (q0 * gz + q1 * gy - q2 * gx)
        if used:
            beta = self._beta
            d0 -= beta * s0
            d1 -= beta * s1
            d2 -= beta * s2
            d3 -= beta * s3
        q0 += d0 * dt
        q1 += d1 * dt
        q2 += d2 * dt
        q3 += d3 * dt
        inv = 1.0 / _sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q = self._q = (q0 * inv, q1 * inv, q2 * inv, q3 * inv)
        self.rates = (gx, gy, gz)
        self._accel_used = used
        return q


#: AHRS strategies by parameter value.
AHRS_FILTERS: dict[str, type[Madgwick]] = {"madgwick": Madgwick}
