"""Combined estimator shell (``--feedback eskf``): IMU + GPS + baro + magnetometer (+ vision) ->
``vehicle_attitude``, ``vehicle_angular_velocity`` and ``vehicle_local_position`` from one
error-state Kalman filter (:mod:`mavfc.lib.eskf`, where the maths and the equations are).

It replaces the AHRS *and* the position estimator with the same topics and record types, so
nothing downstream changes. Why one module: the two-filter chain couples the AHRS's acceleration
compensation to the position filter's bias state; here tilt, velocity and the biases are one state.

Rules around the filter (the same as the position estimator's, for the same reasons):

* **start**: aligned from the first accelerometer sample at rest, with the heading of the first
  magnetometer sample (it waits up to 0.2 s for one); nothing is published before;
* **origin**: the local NED frame is anchored at the first *good* GPS fix (3-D fix, at least
  ``EKF2_REQ_NSATS`` satellites, ``eph <= EKF2_REQ_EPH``, finite); a poor fix is never fused;
* **honest flags**: ``xy_valid`` / ``z_valid`` from the filter (an aid accepted recently);
  ``yaw_valid`` only with a heading aid (magnetometer or vision yaw); ``ref_*`` NaN until an
  origin exists;
* **never NaN, never crash**: non-finite samples are skipped (the lib counts them), a non-finite
  output is not published;
* **vision** (``vehicle_visual_odometry``, local NED): fused per ``EKF2_EV_CTRL`` bits (0
  horizontal position, 1 vertical position, 2 velocity, 3 yaw; PX4's default 15, all four) with
  ``EKF2_EV_DELAY`` and ``EKF2_EVP_NOISE`` / ``EKF2_EVV_NOISE`` / ``EKF2_EVA_NOISE`` (PX4's names). A
  body-frame velocity is rotated into NED with the filter's own attitude (the attitude error's
  effect on that rotation is not modelled: a small-angle approximation). A velocity alone (a VIO
  without position) is horizontal aiding: the position dead-reckons on it and stays valid.
  A change of ``reset_counter`` (the vision system restarted its frame) jumps the position to the
  new frame's, as EKF2 resets to vision; the jump goes out in ``vehicle_local_position``
  (``xy/z_reset_counter``, ``delta_xy_m``/``delta_z_m``, as PX4's), and the flight-mode manager
  moves its held position by it, so in POSCTL / ALTCTL the vehicle stays where it is.

* **rangefinder** (``distance_sensor``, downward): per ``EKF2_RNG_CTRL`` (PX4's: 0 off, 1
  conditional: only below ``EKF2_RNG_A_HMAX`` and slower than ``EKF2_RNG_A_VMAX`` horizontally, 2
  always), noise ``EKF2_RNG_NOISE`` + ``EKF2_RNG_SFE`` x distance, gate ``EKF2_RNG_GATE``, delay
  ``EKF2_RNG_DELAY``. Flat ground assumed (:mod:`mavfc.lib.eskf_range`): while disarmed the
  readings (or ``EKF2_MIN_RNG`` when the sensor is inside its blind zone) teach the ground datum;
  in flight the height follows the range. Invalid readings (quality 0, outside the device's own
  [min, max], another orientation) are not used. ``dist_bottom_m`` is published.

* **failed sensors** (``sensors_status``, the sensor monitor's verdict): a failed baro is not
  fused, so the height follows GPS altitude (EKF2's fallback to GPS height); a failed or
  inconsistent magnetometer is not fused (EKF2 stops mag fusion; the heading then holds on the
  gyro); a failed accelerometer, or one sample beyond its range (a NaN fails that test too), is
  replaced by the specific force of unaccelerated flight, so the attitude keeps coming from the
  gyro and GPS and baro carry the velocity while the commander lands.

The published ``acceleration_ned_m_s2`` is the bias-corrected kinematic acceleration.
"""

from __future__ import annotations

import math
from dataclasses import replace

from mavfc.frames import global_to_local_ned, q_rotate
from mavfc.lib.eskf import _G, ESTIMATORS, Eskf, EskfConfig
from mavfc.lib.eskf_math import _rot
from mavfc.lib.sensor_checks import ACCEL
from mavfc.modules.ahrs import AhrsModule
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.estimator_origin import accepted_origin, gps_good
from mavfc.modules.truth_estimator import EST_POS_RATE
from mavfc.msgs import (
    ROTATION_DOWNWARD_FACING,
    VISION_VELOCITY_BODY_FRD,
    DistanceSensor,
    VehicleAngularVelocity,
    VehicleAttitude,
    VehicleLocalPosition,
    new_record,
)
from mavfc.params import Param

_isfinite = math.isfinite
_ALGOS = tuple(ESTIMATORS)
# Shared with the AHRS (same meaning, and the simulator sets the site's declination by this name).
_SHARED = {p.name: p for p in AhrsModule.PARAMS if p.name in ("ATT_MAG_EN", "ATT_MAG_DECL")}
_MAG_WAIT_US = 200_000
# A reading at the chip's full scale (16 g; the sensor checks' limit is 1 % inside it) is a clipped
# true reading and is used as it is: a hard touchdown's deceleration clips for a sample or two, and
# replacing it by the unaccelerated value made the height sink through the ground after landing (up
# to 0.3 m on seed 0). Beyond the full scale no chip can read: that is garbage.
_ACC_MAX = ACCEL.max_abs / 0.99 * 1.001
_ACC_FALLBACK_NOISE = 2.0  # m/s^2/rtHz: EKF2_ACC_NOISE's maximum


def _euler_yaw(q: tuple[float, float, float, float]) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class EkfModule(Module):
    NAME = "ekf"
    TRIGGER = "sensor_imu"
    SUBSCRIBES = ("sensor_mag", "sensor_baro", "sensor_gps", "vehicle_visual_odometry", "vehicle_status",
                  "sensors_status", "distance_sensor", "vehicle_command_accepted")
    PUBLISHES = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position")
    PARAMS = (
        EST_POS_RATE,
        _SHARED["ATT_MAG_EN"],
        _SHARED["ATT_MAG_DECL"],
        Param("EKF2_ALGO", 0, 0, len(_ALGOS) - 1, "int", "", "Combined estimator: " +
              ", ".join(f"{i} = {n}" for i, n in enumerate(_ALGOS))),
        Param("IMU_INTEG_RATE", 250, 100, 1000, "int", "Hz", "Rate of the filter's state prediction and of "
              "vehicle_attitude (IMU samples are integrated to it, as PX4's vehicle_imu does); the bias-corrected "
              "rates still go out every IMU sample. PX4's default is 200 Hz"),
        Param("EKF2_PREDICT_US", 10000, 1000, 20000, "int", "us", "Covariance prediction period (the "
              "state itself is propagated every IMU sample)"),
        Param("EKF2_GYR_NOISE", 5e-4, 1e-5, 0.1, unit="rad/s/rtHz", description="Gyro noise density"),
        Param("EKF2_ACC_NOISE", 0.005, 1e-4, 2.0, unit="m/s^2/rtHz", description="Accelerometer noise density "
              "(horizontal)"),
        Param("EKF2_ACCZ_NOISE", 0.005, 1e-4, 2.0, unit="m/s^2/rtHz", description="Accelerometer noise density, "
              "vertical: how far the height trusts the IMU over the baro"),
        Param("EKF2_GYR_B_NOISE", 1e-5, 0.0, 0.01, unit="rad/s^2/rtHz", description="Gyro bias random walk"),
        Param("EKF2_ACC_B_NOISE", 3e-4, 0.0, 0.1, unit="m/s^3/rtHz", description="Accelerometer bias random "
              "walk"),
        Param("EKF2_BAROB_NOISE", 0.002, 0.0, 1.0, unit="m/s/rtHz", description="Baro offset random walk"),
        Param("EKF2_GBIAS_INIT", 0.004, 0.0, 0.2, unit="rad/s", description="Gyro bias 1-sigma at start"),
        Param("EKF2_ABIAS_INIT", 0.02, 0.0, 1.0, unit="m/s^2", description="Accelerometer bias 1-sigma at "
              "start (horizontally the filter keeps this belief until the vehicle turns)"),
        Param("EKF2_GPS_DELAY", 120.0, 0.0, 400.0, unit="ms", description="GPS latency (measurement time = "
              "arrival stamp - this)"),
        Param("EKF2_GPS_P_NOISE", 1.0, 0.01, 10.0, unit="m", description="GPS horizontal position noise"),
        Param("EKF2_GPS_V_NOISE", 0.03, 0.01, 5.0, unit="m/s", description="GPS horizontal velocity noise"),
        Param("EKF2_GPSVZ_NOISE", 0.06, 0.01, 5.0, unit="m/s", description="GPS vertical velocity noise"),
        Param("EKF2_GPS_Z_NOISE", 1.0, 0.01, 50.0, unit="m", description="GPS altitude noise (high: it only "
              "steers the baro offset)"),
        Param("EKF2_BARO_NOISE", 0.15, 0.01, 10.0, unit="m", description="Barometric altitude noise"),
        Param("EKF2_HEAD_NOISE", 0.05, 0.001, 1.0, unit="rad", description="Magnetometer heading noise"),
        Param("EKF2_EV_CTRL", 15, 0, 15, "int", "", "Vision aiding bits: 1 horizontal position, 2 vertical "
              "position, 4 velocity, 8 yaw"),
        Param("EKF2_EV_DELAY", 0.0, 0.0, 300.0, unit="ms", description="Vision measurement delay"),
        Param("EKF2_EVP_NOISE", 0.1, 0.001, 10.0, unit="m", description="Vision position noise (minimum)"),
        Param("EKF2_EVA_NOISE", 0.05, 0.001, 1.0, unit="rad", description="Vision yaw noise"),
        Param("EKF2_EVV_NOISE", 0.1, 0.01, 10.0, unit="m/s", description="Vision velocity noise (minimum)"),
        Param("EKF2_RNG_CTRL", 1, 0, 2, "int", "", "Rangefinder height fusion: 0 disabled, 1 conditional "
              "(below EKF2_RNG_A_HMAX, slower than EKF2_RNG_A_VMAX), 2 enabled (flat ground assumed)"),
        Param("EKF2_RNG_NOISE", 0.1, 0.01, 1.0, unit="m", description="Rangefinder noise at zero distance"),
        Param("EKF2_RNG_SFE", 0.05, 0.0, 0.2, unit="m/m", description="Rangefinder noise growth with distance"),
        Param("EKF2_RNG_GATE", 5.0, 1.0, 100.0, unit="SD", description="Rangefinder innovation gate"),
        Param("EKF2_RNG_DELAY", 5.0, 0.0, 300.0, unit="ms", description="Rangefinder measurement delay"),
        Param("EKF2_MIN_RNG", 0.1, 0.01, 5.0, unit="m", description="Expected rangefinder reading on the "
              "ground (used there while the sensor reads nothing valid)"),
        Param("EKF2_RNG_A_HMAX", 5.0, 1.0, 10.0, unit="m", description="Conditional range aid: maximum "
              "height above ground"),
        Param("EKF2_RNG_A_VMAX", 1.0, 0.1, 2.0, unit="m/s", description="Conditional range aid: maximum "
              "horizontal speed"),
        Param("EKF2_ZUPT_NOISE", 0.01, 0.0, 1.0, unit="m/s", description="Zero-velocity update while disarmed "
              "(0 = off)"),
        Param("EKF2_GATE", 5.0, 1.0, 100.0, unit="SD", description="Innovation gate (standard deviations)"),
        Param("EKF2_RESET_T", 2.0, 0.1, 60.0, unit="s", description="GPS position rejected this long: reset to "
              "it; baro rejected this long: re-reference it"),
        Param("EKF2_NOAID_T", 5.0, 0.5, 60.0, unit="s", description="No accepted aid this long: the channel is "
              "flagged invalid"),
        Param("EKF2_REQ_EPH", 3.0, 0.1, 100.0, unit="m", description="GPS fix used only with eph at most this"),
        Param("EKF2_REQ_NSATS", 6, 0, 50, "int", "", "GPS fix used only with at least this many satellites"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_sub = self.sub("sensor_imu")
        self._mag_sub = self.sub("sensor_mag")
        self._baro_sub = self.sub("sensor_baro")
        self._gps_sub = self.sub("sensor_gps")
        self._ev_sub = self.sub("vehicle_visual_odometry")
        self._status_sub = self.sub("vehicle_status")
        self._sensors_sub = self.sub("sensors_status")
        self._sensors_t = self._sensors_sub.live  # read every IMU sample: an attribute, not a call
        self._rng_sub = self.sub("distance_sensor")
        self._cmd_sub = self.sub("vehicle_command_accepted")  # SET_GPS_GLOBAL_ORIGIN
        self._next_zupt_us = 0
        self._att_pub = self.pub("vehicle_attitude")
        self._rates_pub = self.pub("vehicle_angular_velocity")
        self._lpos_pub = self.pub("vehicle_local_position")
        self._algo = 0
        self.est: Eskf = ESTIMATORS[_ALGOS[0]]()  # public: tests and logs read its counters
        self._mag: tuple[float, float, float] | None = None
        self._first_us = -1
        self._ref_lat = self._ref_lon = math.nan
        self._next_pub_us = 0
        self._ev_yaw_seen = False
        self._ev_reset = -1  # the vision reset_counter last seen (-1: none yet)
        self.gps_poor = 0
        self._accel_failed = False
        # IMU integration (IMU_INTEG_RATE): sums of the samples since the last prediction
        self._integ_min_us = 3600.0
        self._acc_n = 0
        self._acc_g = [0.0, 0.0, 0.0]
        self._acc_a = [0.0, 0.0, 0.0]
        self._last_pred_us = -1
        self._pending_mag: tuple[float, float, float] | None = None

    def on_params(self) -> None:
        p = self.p
        cfg = EskfConfig(
            gyro_noise=p("EKF2_GYR_NOISE"), accel_noise=p("EKF2_ACC_NOISE"), accel_noise_z=p("EKF2_ACCZ_NOISE"),
            gyro_bias_noise=p("EKF2_GYR_B_NOISE"),
            accel_bias_noise=p("EKF2_ACC_B_NOISE"), baro_bias_noise=p("EKF2_BAROB_NOISE"),
            gps_delay_s=p("EKF2_GPS_DELAY") * 1e-3, gps_pos_noise_m=p("EKF2_GPS_P_NOISE"),
            gps_vel_noise_m_s=p("EKF2_GPS_V_NOISE"), gps_vz_noise_m_s=p("EKF2_GPSVZ_NOISE"),
            gps_alt_noise_m=p("EKF2_GPS_Z_NOISE"), baro_noise_m=p("EKF2_BARO_NOISE"),
            heading_noise_rad=p("EKF2_HEAD_NOISE"), rng_noise_m=p("EKF2_RNG_NOISE"), rng_sfe=p("EKF2_RNG_SFE"),
            rng_gate_sigma=p("EKF2_RNG_GATE"), rng_delay_s=p("EKF2_RNG_DELAY") * 1e-3,
            ev_delay_s=p("EKF2_EV_DELAY") * 1e-3,
            ev_pos_noise_m=p("EKF2_EVP_NOISE"), ev_yaw_noise_rad=p("EKF2_EVA_NOISE"), gate_sigma=p("EKF2_GATE"),
            ev_vel_noise_m_s=p("EKF2_EVV_NOISE"),
            reset_timeout_s=p("EKF2_RESET_T"), noaid_timeout_s=p("EKF2_NOAID_T"),
            pred_rate_hz=1e6 / p("EKF2_PREDICT_US"), gyro_bias_init=p("EKF2_GBIAS_INIT"),
            accel_bias_init=p("EKF2_ABIAS_INIT"))
        self._cfg = cfg
        # With the accelerometer replaced, the velocity is the aids' alone: its process noise is
        # EKF2_ACC_NOISE's maximum, so GPS and baro pass the gate and steer it (the normal tuning
        # is untouched while the accelerometer is healthy).
        self._cfg_no_accel = replace(cfg, accel_noise=_ACC_FALLBACK_NOISE, accel_noise_z=_ACC_FALLBACK_NOISE)
        algo = int(p("EKF2_ALGO"))
        if algo != self._algo:  # a new strategy starts afresh (one entry today)
            self.est = ESTIMATORS[_ALGOS[algo]](cfg)
            self._algo = algo
            self._first_us = -1
            self._accel_failed = False
            self._last_pred_us = -1
            self._acc_n = 0
            self._acc_g = [0.0, 0.0, 0.0]
            self._acc_a = [0.0, 0.0, 0.0]
        else:
            self.est.configure(self._cfg_no_accel if self._accel_failed else cfg)
        # a prediction once this much has passed since the last (0.9 of the period: jitter margin)
        self._integ_min_us = 0.9 * int(round(1e6 / p("IMU_INTEG_RATE")))
        self._use_mag = bool(p("ATT_MAG_EN"))
        self._decl = math.radians(p("ATT_MAG_DECL"))
        ev = int(p("EKF2_EV_CTRL"))
        self._ev_h, self._ev_v, self._ev_vel, self._ev_yaw = bool(ev & 1), bool(ev & 2), bool(ev & 4), bool(ev & 8)
        self._pub_period_us = int(1e6 / p("EST_POS_RATE_HZ"))
        self._zupt_noise = p("EKF2_ZUPT_NOISE")
        self._req_eph = p("EKF2_REQ_EPH")
        self._req_nsats = int(p("EKF2_REQ_NSATS"))
        self._rng_ctrl = int(p("EKF2_RNG_CTRL"))
        self._min_rng = p("EKF2_MIN_RNG")
        self._rng_hmax = p("EKF2_RNG_A_HMAX")
        self._rng_vmax = p("EKF2_RNG_A_VMAX")

    def run(self) -> None:
        imu = self._imu_sub.update()
        if imu is None:
            return
        est = self.est
        t = imu.timestamp_sample_us
        if self._cmd_sub.updated():
            origin = accepted_origin(self._cmd_sub, est)
            if origin is not None:
                self._ref_lat, self._ref_lon = origin
        failed = self._sensors_t.last
        mag_msg = self._mag_sub.update() if self._use_mag else None
        if failed is not None and failed.mag_present and not failed.mag_healthy:
            mag_msg = None
        new_mag = None
        if mag_msg is not None:
            m = mag_msg.field_frd_gauss
            if _isfinite(m[0] + m[1] + m[2]) and (m[0] or m[1] or m[2]):
                self._mag = new_mag = m
        if not est.initialised:
            if self._first_us < 0:
                self._first_us = t
            if self._use_mag and self._mag is None and t - self._first_us < _MAG_WAIT_US:
                return
            if not est.align(imu.accel_frd_m_s2, self._mag if self._use_mag else None, self._decl):
                return
            new_mag = None
        accel = imu.accel_frd_m_s2
        ax, ay, az = accel
        accel_failed = failed is not None and failed.accel_present and not failed.accel_healthy
        if accel_failed != self._accel_failed:
            self._accel_failed = accel_failed
            est.configure(self._cfg_no_accel if accel_failed else self._cfg)
        if accel_failed or not (
                -_ACC_MAX < ax < _ACC_MAX and -_ACC_MAX < ay < _ACC_MAX and -_ACC_MAX < az < _ACC_MAX):
            # failed, or this sample beyond the chip's full scale (garbage before the monitor has seen enough of it)
            r, b = _rot(est.q), est.accel_bias  # hover: R f = (0, 0, -g), plus the bias predict removes
            accel = (b[0] - _G * r[6], b[1] - _G * r[7], b[2] - _G * r[8])
        gyro = imu.gyro_frd_rad_s
        early = self._last_pred_us >= 0 and t - self._last_pred_us < self._integ_min_us
        if early or self._acc_n:
            # IMU faster than IMU_INTEG_RATE: integrate (the mean over the interval is what the prediction
            # needs), and send the rate loop each sample's bias-corrected rates meanwhile
            n = self._acc_n
            sg, sa = self._acc_g, self._acc_a
            if _isfinite(gyro[0] + gyro[1] + gyro[2] + accel[0] + accel[1] + accel[2]):
                n += 1
                sg[0] += gyro[0]
                sg[1] += gyro[1]
                sg[2] += gyro[2]
                sa[0] += accel[0]
                sa[1] += accel[1]
                sa[2] += accel[2]
            else:
                est.bad_inputs += 1  # skipped, as the filter's own predict skips it
            if early:
                self._acc_n = n
                if new_mag is not None:
                    self._pending_mag = new_mag  # fused with the next prediction
                b = est.gyro_bias
                w = (gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2])
                if _isfinite(w[0] + w[1] + w[2]):
                    self._rates_pub.publish(new_record(VehicleAngularVelocity, (imu.timestamp_us, t, w)))
                return
            if n:
                inv = 1.0 / n
                gyro = (sg[0] * inv, sg[1] * inv, sg[2] * inv)
                accel = (sa[0] * inv, sa[1] * inv, sa[2] * inv)
            self._acc_n = 0
            self._acc_g = [0.0, 0.0, 0.0]
            self._acc_a = [0.0, 0.0, 0.0]
        self._last_pred_us = t
        est.predict(t, gyro, accel)
        if new_mag is None and self._pending_mag is not None:
            new_mag = self._pending_mag
        self._pending_mag = None
        if new_mag is not None:
            est.fuse_mag_heading(new_mag, self._decl)
        baro = self._baro_sub.update()
        if baro is not None and not (failed is not None and failed.baro_present and not failed.baro_healthy):
            est.fuse_baro(baro.timestamp_sample_us, baro.altitude_amsl_m)
        gps = self._gps_sub.update()
        if gps is not None:
            if not gps_good(gps, self._req_nsats, self._req_eph):
                self.gps_poor += 1
            else:
                if not _isfinite(self._ref_lat):  # the origin: the first good fix
                    self._ref_lat, self._ref_lon = gps.lat_deg, gps.lon_deg
                n, e, _ = global_to_local_ned(gps.lat_deg, gps.lon_deg, 0.0, self._ref_lat, self._ref_lon, 0.0)
                est.fuse_gps(gps.timestamp_sample_us, n, e, gps.alt_amsl_m, gps.vel_ned_m_s)
        if self._zupt_noise > 0.0 and t >= self._next_zupt_us:
            st = self._status_sub.latest()
            if st is not None and not st.armed:  # disarmed: on the ground, at rest
                self._next_zupt_us = t + 10_000
                est.fuse_zero_velocity(self._zupt_noise)
        rng = self._rng_sub.update()
        if rng is not None and self._rng_ctrl:
            self._fuse_range(rng)
        ev = self._ev_sub.update()
        if ev is not None:
            if ev.reset_counter != self._ev_reset:
                if self._ev_reset >= 0 and (self._ev_h or self._ev_v):  # a new vision frame: jump to it
                    est.vision_reset(ev.position_ned_m, self._ev_h, self._ev_v)
                self._ev_reset = ev.reset_counter
            v = ev.velocity_m_s
            if self._ev_vel and _isfinite(v[0] + v[1] + v[2]):
                if ev.velocity_frame == VISION_VELOCITY_BODY_FRD:
                    v = q_rotate(est.q, v)  # body FRD -> NED with the filter's attitude
                est.fuse_vision_velocity(ev.timestamp_sample_us, v, ev.velocity_variance_m2_s2)
            qv = ev.q_wxyz
            yaw = _euler_yaw(qv) if self._ev_yaw and _isfinite(qv[0] + qv[1] + qv[2] + qv[3]) else math.nan
            self._ev_yaw_seen = self._ev_yaw_seen or _isfinite(yaw)
            est.fuse_vision(ev.timestamp_sample_us, ev.position_ned_m, yaw, self._ev_h, self._ev_v, self._ev_yaw,
                            ev.position_variance_m2)
        q = est.q
        w = est.rates
        if not _isfinite(q[0] + q[1] + q[2] + q[3] + w[0] + w[1] + w[2]):
            return
        now = imu.timestamp_us
        self._att_pub.publish(new_record(VehicleAttitude, (now, t, q, self._mag is not None or self._ev_yaw_seen)))
        self._rates_pub.publish(new_record(VehicleAngularVelocity, (now, t, w)))
        if t < self._next_pub_us:
            return
        self._next_pub_us = max(self._next_pub_us + self._pub_period_us, t)
        (px, py, pz), (vx, vy, vz), (ax, ay, az) = est.position, est.velocity, est.acceleration
        if not _isfinite(px + py + pz + vx + vy + vz + ax + ay + az):
            return
        has_ref = _isfinite(self._ref_lat)
        self._lpos_pub.publish(VehicleLocalPosition(
            now, t, (px, py, pz), (vx, vy, vz), (ax, ay, az), _euler_yaw(q), est.xy_valid, est.z_valid,
            self._ref_lat, self._ref_lon, est.ref_alt_amsl_m if has_ref else math.nan, est.eph_m, est.epv_m,
            est.dist_bottom_m, est.dist_bottom_valid, est.xy_reset_counter, est.xy_reset_delta, est.z_reset_counter,
            est.z_reset_delta))

    def _fuse_range(self, r: DistanceSensor) -> None:
        """One distance_sensor record: validity, the on-ground rule and the conditional mode."""
        if r.orientation != ROTATION_DOWNWARD_FACING:
            return
        st = self._status_sub.latest()
        on_ground = st is not None and not st.armed
        d = r.current_distance_m
        valid = r.signal_quality != 0 and r.min_distance_m <= d <= r.max_distance_m
        if not valid:
            # blind zone on the ground: the expected ground reading stands in (PX4's EKF2_MIN_RNG)
            if on_ground and _isfinite(d) and d <= r.min_distance_m:
                self.est.fuse_range(r.timestamp_sample_us, self._min_rng, True)
            return
        if not on_ground and self._rng_ctrl == 1:
            v = self.est.velocity
            h = self.est.dist_bottom_m
            if v[0] * v[0] + v[1] * v[1] > self._rng_vmax ** 2 or not h < self._rng_hmax:
                if _isfinite(h):
                    return
        self.est.fuse_range(r.timestamp_sample_us, d, on_ground, r.variance_m2)
