"""Seeded sensor models: plant state -> the HAL sample types of :mod:`mavfc.hal.base`.

Each model owns its own ``random.Random`` stream seeded from the simulator seed and the model's
name, so one sensor's draws never shift another's (adding a GPS read does not change the IMU
noise), and the same seed gives bit-identical samples. ``noise=False`` turns every random term
(white noise, bias, random walk) off for truth-grade tests; deterministic signal processing
(the IMU low-pass, GPS latency, range clipping) stays on.

Timestamps are simulator time in microseconds. The simulator calls each model only at exact
multiples of that sensor's period, so samples are evenly spaced like a real sensor's.

Noise convention (IMU): a datasheet noise density ``N`` (unit/sqrt(Hz)) becomes a per-sample
standard deviation ``N * sqrt(f_s)`` at output rate ``f_s`` (the Kalibr / Gazebo / RotorPy
discretisation: white noise of density N averaged over one sample period). The datasheet's own
check agrees: 0.005 deg/s/sqrt(Hz) over a 100 Hz bandwidth is its quoted 0.05 deg/s RMS. The noise
is added *after* the DLPF, i.e. we do not claim the DLPF band-limits it; the DLPF's job here is
the signal's phase lag, which is what a controller notices. Consequence: the per-sample noise
is white and exactly ``N * sqrt(f_s)``, slightly pessimistic at 1 kHz (a real DLPF at 42 Hz would
give ~``N * sqrt(66 Hz)`` per sample, but correlated); the low-frequency density, which is what
drives attitude drift, is the datasheet's.
"""

from __future__ import annotations

import math
import random
from collections import deque

from mavfc.frames import local_ned_to_global
from mavfc.hal.base import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, RangeSample

from .vehicle import BaroParams, BatteryParams, GpsParams, ImuParams, MagParams, RangefinderParams

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

_new_record = tuple.__new__
_sqrt, _log, _cos, _sin, _TWO_PI = math.sqrt, math.log, math.cos, math.sin, math.tau  # random.TWOPI


def _rng(seed: int | str, name: str) -> random.Random:
    """A private stream per model. String seeds go through SHA-512 in ``random.seed``, so the
    stream is stable across processes (no PYTHONHASHSEED dependence)."""
    return random.Random(f"mavfc-sim:{seed}:{name}")


def rotate_inv(q: Quat, v: Vec3) -> Vec3:
    """World -> body for attitude ``q`` (inlined copy of :func:`mavfc.frames.q_rotate_inv`)."""
    w, x, y, z = q
    x, y, z = -x, -y, -z
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


# ------------------------------------------------------------------------------- IMU


class ImuModel:
    """MPU-6050-like IMU: DLPF at the physics rate, samples at the IMU rate.

    ``update`` runs every physics step (it is the DLPF); ``sample`` adds bias and noise to the
    filtered signal and clips to the full-scale range. Bias is a constant per axis drawn from the
    seed (a turn-on bias left after calibration); there is no bias random walk.
    """

    def __init__(self, params: ImuParams, physics_hz: float, imu_hz: float, seed: int | str = 0,
                 noise: bool = True) -> None:
        self.params = params
        self.noise = noise
        self.imu_hz = float(imu_hz)
        rng = _rng(seed, "imu")
        self._gauss = rng.gauss
        self._rnd = rng.random  # sample() draws its normals as inline Box-Muller pairs
        self._gyro_range, self._accel_range = params.gyro_range_rad_s, params.accel_range_m_s2
        self._temperature_c = params.temperature_c
        if noise:
            bg, ba = params.gyro_bias_max_rad_s, params.accel_bias_max_m_s2
            self.gyro_bias: Vec3 = (rng.uniform(-bg, bg), rng.uniform(-bg, bg), rng.uniform(-bg, bg))
            self.accel_bias: Vec3 = (rng.uniform(-ba, ba), rng.uniform(-ba, ba), rng.uniform(-ba, ba))
            self.gyro_sigma = params.gyro_noise_density_rad_s_rthz * math.sqrt(self.imu_hz)
            self.accel_sigma = params.accel_noise_density_m_s2_rthz * math.sqrt(self.imu_hz)
        else:
            self.gyro_bias = self.accel_bias = (0.0, 0.0, 0.0)
            self.gyro_sigma = self.accel_sigma = 0.0
        fc = params.dlpf_cutoff_hz
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * fc / physics_hz) if fc > 0.0 else 1.0
        self.reset()

    def reset(self) -> None:
        self._init = False
        self._f: Vec3 = (0.0, 0.0, 0.0)  # filtered specific force, FRD
        self._w: Vec3 = (0.0, 0.0, 0.0)  # filtered body rate

    def update(self, specific_force_ned: Vec3, q: Quat, rates_frd: Vec3) -> None:
        """Feed one physics step of truth into the DLPF."""
        self.update_accel(specific_force_ned, 0.0, q, rates_frd)

    def update_accel(self, accel_ned: Vec3, g: float, q: Quat, rates_frd: Vec3) -> None:
        """:meth:`update` with the specific force given as acceleration and gravity
        (``accel_ned - (0, 0, g)``): the simulator's per-physics-step call, without building the
        intermediate tuple."""
        w, x, y, z = q
        x, y, z = -x, -y, -z
        vx, vy, vz = accel_ned
        vz = vz - g
        tx = 2.0 * (y * vz - z * vy)
        ty = 2.0 * (z * vx - x * vz)
        tz = 2.0 * (x * vy - y * vx)
        fx = vx + w * tx + (y * tz - z * ty)
        fy = vy + w * ty + (z * tx - x * tz)
        fz = vz + w * tz + (x * ty - y * tx)
        if not self._init:  # start the filter settled, no start-up transient
            self._f = (fx, fy, fz)
            self._w = rates_frd
            self._init = True
            return
        a = self._alpha
        f0, f1, f2 = self._f
        w0, w1, w2 = self._w
        r0, r1, r2 = rates_frd
        self._f = (f0 + a * (fx - f0), f1 + a * (fy - f1), f2 + a * (fz - f2))
        self._w = (w0 + a * (r0 - w0), w1 + a * (r1 - w1), w2 + a * (r2 - w2))

    def sample(self, t_us: int) -> ImuSample:
        """Bias + white noise on the filtered signal, clipped to full scale (every IMU period).

        The six standard normals are the very values six ``rng.gauss(0.0, 1.0)`` calls give:
        CPython's ``Random.gauss`` (3.11) computes a Box-Muller pair from two ``random()`` draws
        and caches the second value, so three pairs with no cache in between are the same
        sequence for a generator nobody else draws normals from (``gauss_next`` is None when it
        starts). Written out here they cost no Python call but ``random()`` itself, on a path
        that runs at the IMU rate. ``tests/sim/test_sim_sensors.py`` checks the equality, so a
        Python whose ``gauss`` differs fails there instead of silently changing the noise."""
        f0, f1, f2 = self._f
        w0, w1, w2 = self._w
        if self.noise:
            rnd, sg, sa = self._rnd, self.gyro_sigma, self.accel_sigma
            bg0, bg1, bg2 = self.gyro_bias
            ba0, ba1, ba2 = self.accel_bias
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            w0 += bg0 + sg * (_cos(x2pi) * g2rad)
            w1 += bg1 + sg * (_sin(x2pi) * g2rad)
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            w2 += bg2 + sg * (_cos(x2pi) * g2rad)
            f0 += ba0 + sa * (_sin(x2pi) * g2rad)
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            f1 += ba1 + sa * (_cos(x2pi) * g2rad)
            f2 += ba2 + sa * (_sin(x2pi) * g2rad)
        rg, ra = self._gyro_range, self._accel_range
        if not (-rg < w0 < rg and -rg < w1 < rg and -rg < w2 < rg):
            w0, w1, w2 = (max(-rg, min(rg, w0)), max(-rg, min(rg, w1)), max(-rg, min(rg, w2)))
        if not (-ra < f0 < ra and -ra < f1 < ra and -ra < f2 < ra):
            f0, f1, f2 = (max(-ra, min(ra, f0)), max(-ra, min(ra, f1)), max(-ra, min(ra, f2)))
        # the C tuple constructor: the same record as ImuSample(...) without its Python __new__
        return _new_record(ImuSample, (t_us, (w0, w1, w2), (f0, f1, f2), self._temperature_c))


# ------------------------------------------------------------------------------- magnetometer


class MagModel:
    """Earth field (fixed, from the vehicle file) rotated into FRD, plus white noise (gauss)."""

    def __init__(self, params: MagParams, seed: int | str = 0, noise: bool = True) -> None:
        self.params = params
        self.noise = noise
        self.field_ned: Vec3 = params.field_ned_gauss
        self._gauss = _rng(seed, "mag").gauss

    def sample(self, t_us: int, q: Quat) -> MagSample:
        bx, by, bz = rotate_inv(q, self.field_ned)
        if self.noise:
            s, g = self.params.noise_gauss, self._gauss
            bx += s * g(0.0, 1.0)
            by += s * g(0.0, 1.0)
            bz += s * g(0.0, 1.0)
        return MagSample(t_us, (bx, by, bz))


# ------------------------------------------------------------------------------- barometer

ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_K_M = 0.0065
ISA_EXPONENT = 5.255877  # g0 * M / (R * L)


def isa_pressure_pa(alt_amsl_m: float) -> float:
    """ISA troposphere pressure at geometric ~ geopotential altitude (valid below 11 km)."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_M * alt_amsl_m / ISA_T0_K) ** ISA_EXPONENT


def isa_altitude_m(pressure_pa: float) -> float:
    """Inverse of :func:`isa_pressure_pa` (what a baro altimeter computes)."""
    return ISA_T0_K / ISA_LAPSE_K_M * (1.0 - (pressure_pa / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


class BaroModel:
    """MS5611-like: ISA pressure at the vehicle's altitude AMSL plus white noise (Pa)."""

    def __init__(self, params: BaroParams, seed: int | str = 0, noise: bool = True) -> None:
        self.params = params
        self.noise = noise
        self._gauss = _rng(seed, "baro").gauss

    def sample(self, t_us: int, alt_amsl_m: float) -> BaroSample:
        p = isa_pressure_pa(alt_amsl_m)
        if self.noise:
            p += self.params.noise_pa * self._gauss(0.0, 1.0)
        return BaroSample(t_us, p, ISA_T0_K - ISA_LAPSE_K_M * alt_amsl_m - 273.15)


# ------------------------------------------------------------------------------- rangefinder


class RangefinderModel:
    """Downward single-beam lidar (TFmini-S-like) over flat ground at NED z = 0.

    The beam runs along body +z, so it meets the ground after ``h / cos(tilt)`` where ``h`` is the
    lens height (``ground_clearance_m`` above the vehicle's reference point's height) and
    ``cos(tilt)`` the world-down component of body z; the vehicle tilted 20 deg at 2 m reads 2.13 m.
    The reading is the true slant distance + constant bias + white noise (sigma the larger of
    ``noise_m`` and ``noise_fraction * d``), quantised to ``resolution_m``. Outside [min, max] (or
    pointing at or above the horizon) the chip has no valid target: the sample carries quality 0
    and the distance clipped to the limit, as a driver reports a lost target. Not modelled: the
    beam's footprint (2 deg FOV), reflectivity and sunlight (which shorten the range), the lens
    offset from the centre of gravity, and terrain that is not flat.
    """

    def __init__(self, params: RangefinderParams, seed: int | str = 0, noise: bool = True) -> None:
        self.params = params
        self.noise = noise
        self._gauss = _rng(seed, "rangefinder").gauss

    def sample(self, t_us: int, down_m: float, q: Quat) -> RangeSample:
        p = self.params
        w, x, y, z = q
        cos_tilt = 1.0 - 2.0 * (x * x + y * y)  # R[2][2]: body z . world down
        h = p.ground_clearance_m - down_m
        lo, hi = p.min_range_m, p.max_range_m
        if cos_tilt <= 1e-3 or h <= 0.0:
            return RangeSample(t_us, hi if cos_tilt <= 1e-3 else lo, lo, hi, 0)
        d = h / cos_tilt + p.bias_m
        if self.noise:
            d += max(p.noise_m, p.noise_fraction * d) * self._gauss(0.0, 1.0)
        if p.resolution_m > 0.0:
            d = round(d / p.resolution_m) * p.resolution_m
        if not lo <= d <= hi:
            return RangeSample(t_us, max(lo, min(hi, d)), lo, hi, 0)
        return RangeSample(t_us, d, lo, hi, -1)


# ------------------------------------------------------------------------------- GPS


GPS_UERE_M = 2.5  # user equivalent range error: accuracy = DOP * UERE (mavfc.drivers.gps.NMEA_UERE_M)


class GpsModel:
    """GPS receiver: truth + white noise + Gauss-Markov bias, delivered after a fixed latency.

    ``measure`` is called at every GPS epoch and queues a sample; ``poll`` returns the newest
    sample whose latency has elapsed. By default the delivered sample is stamped with its
    *arrival* time, as a real serial GPS driver sees it (the estimator must know the latency,
    like PX4's EKF2_GPS_DELAY); ``stamp_measurement_time=True`` stamps the epoch instead.
    """

    def __init__(self, params: GpsParams, home_lat_deg: float, home_lon_deg: float, home_alt_m: float,
                 seed: int | str = 0, noise: bool = True, stamp_measurement_time: bool = False,
                 geoid_separation_m: float = 0.0) -> None:
        self.params = params
        self.noise = noise
        self.home = (home_lat_deg, home_lon_deg, home_alt_m)
        self.geoid_separation_m = geoid_separation_m
        # What the receiver reports about itself, from the error model's own sigmas: the 3-D speed
        # accuracy of the Doppler velocity, and DOPs from the reported accuracies over a typical
        # UERE (the convention the emulated NMEA receiver and the NMEA driver share).
        self.speed_acc_m_s = math.sqrt(2.0 * params.vel_noise_xy_m_s ** 2 + params.vel_noise_z_m_s ** 2)
        self.hdop, self.vdop = params.eph_m / GPS_UERE_M, params.epv_m / GPS_UERE_M
        self.latency_us = int(round(params.latency_s * 1e6))
        self.stamp_measurement_time = stamp_measurement_time
        period = 1.0 / params.rate_hz
        a = math.exp(-period / params.bias_correlation_time_s) if params.bias_correlation_time_s > 0 else 0.0
        k = math.sqrt(1.0 - a * a)
        self._bias_a = a
        self._bias_b = (params.bias_sigma_xy_m * k, params.bias_sigma_xy_m * k, params.bias_sigma_z_m * k)
        self._rng = _rng(seed, "gps")
        g = self._rng.gauss
        # start the bias in its stationary distribution (a receiver that has been on for a while)
        self.bias_ned: Vec3 = ((params.bias_sigma_xy_m * g(0.0, 1.0), params.bias_sigma_xy_m * g(0.0, 1.0),
                                params.bias_sigma_z_m * g(0.0, 1.0)) if noise else (0.0, 0.0, 0.0))
        # (due_us, measured_us, (lat, lon, alt, vel_ned))
        self._queue: deque[tuple[int, int, tuple[float, float, float, Vec3]]] = deque()

    def reset_queue(self) -> None:
        self._queue.clear()

    def measure(self, t_us: int, position_ned: Vec3, velocity_ned: Vec3) -> None:
        px, py, pz = position_ned
        vx, vy, vz = velocity_ned
        if self.noise:
            p, g = self.params, self._rng.gauss
            a, (b0, b1, b2) = self._bias_a, self._bias_b
            e0, e1, e2 = self.bias_ned
            e0 = a * e0 + b0 * g(0.0, 1.0)
            e1 = a * e1 + b1 * g(0.0, 1.0)
            e2 = a * e2 + b2 * g(0.0, 1.0)
            self.bias_ned = (e0, e1, e2)
            px += e0 + p.pos_noise_xy_m * g(0.0, 1.0)
            py += e1 + p.pos_noise_xy_m * g(0.0, 1.0)
            pz += e2 + p.pos_noise_z_m * g(0.0, 1.0)
            vx += p.vel_noise_xy_m_s * g(0.0, 1.0)
            vy += p.vel_noise_xy_m_s * g(0.0, 1.0)
            vz += p.vel_noise_z_m_s * g(0.0, 1.0)
        lat, lon, alt = local_ned_to_global((px, py, pz), *self.home)
        self._queue.append((t_us + self.latency_us, t_us, (lat, lon, alt, (vx, vy, vz))))

    def poll(self, t_us: int) -> GpsSample | None:
        """Newest sample due by ``t_us`` (older due samples are dropped: the HAL keeps the newest)."""
        q = self._queue
        item = None
        while q and q[0][0] <= t_us:
            item = q.popleft()
        if item is None:
            return None
        _, meas_us, (lat, lon, alt, vel) = item
        p = self.params
        s_acc = self.speed_acc_m_s
        speed = math.hypot(vel[0], vel[1])
        # course accuracy: the speed error seen across the track; while the speed is not above its
        # own noise (2 sigma) the course is undefined, and receivers report it as such (180 deg)
        heading_acc = math.pi if speed <= 2.0 * s_acc else math.atan2(s_acc, speed)
        # arrival = this poll (the first physics step at or after epoch + latency)
        return GpsSample(meas_us if self.stamp_measurement_time else t_us, lat, lon, alt, vel,
                         p.fix_type, p.satellites, p.eph_m, p.epv_m, alt + self.geoid_separation_m, s_acc,
                         heading_acc, self.hdop, self.vdop)


# ------------------------------------------------------------------------------- battery


class BatteryModel:
    """LiPo pack: V = OCV(soc) - I R, with I from the rotors' shaft power.

    Electrical power = shaft power / motor efficiency, drawn at constant power, so
    ``I = P / V + I_avionics`` and ``V = OCV - I R`` are solved together (a quadratic in V) instead
    of lagging one step. Charge is integrated at the battery sample rate. The sag does not feed
    back into thrust (the ESC is assumed to regulate thrust while the pack can supply it).
    """

    def __init__(self, params: BatteryParams, motor_efficiency: float, seed: int | str = 0,
                 noise: bool = True) -> None:
        self.params = params
        self.noise = noise
        self.motor_efficiency = motor_efficiency
        self._gauss = _rng(seed, "battery").gauss
        self.discharged_mah = 0.0
        self.voltage_v = params.open_circuit_voltage(1.0)
        self.current_a = 0.0

    def sample(self, t_us: int, shaft_power_w: float, dt_s: float) -> BatterySample:
        p = self.params
        soc = 1.0 - self.discharged_mah / p.capacity_mah
        e = p.open_circuit_voltage(soc)
        r = p.internal_resistance_ohm
        pe = shaft_power_w / self.motor_efficiency
        b = e - r * p.avionics_current_a
        disc = b * b - 4.0 * r * pe
        v = 0.5 * (b + math.sqrt(disc)) if disc > 0.0 else 0.5 * b  # beyond max power: collapse
        i = (e - v) / r if r > 0.0 else pe / v + p.avionics_current_a
        self.discharged_mah += i * dt_s / 3.6  # A*s -> mAh
        self.voltage_v, self.current_a = v, i
        if self.noise:
            v += p.voltage_noise_v * self._gauss(0.0, 1.0)
            i += p.current_noise_a * self._gauss(0.0, 1.0)
        return BatterySample(t_us, v, i, self.discharged_mah)
