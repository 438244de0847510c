"""AHRS shell: turns ``sensor_imu`` (+ ``sensor_mag``) into ``vehicle_attitude`` and
``vehicle_angular_velocity`` with a filter chosen by ``ATT_ALGO`` (Madgwick, IMU or MARG variant).

Why the extras around the filter:
* it starts aligned from the first accelerometer (+ magnetometer) sample, so the vehicle can arm
  at once instead of waiting for the filter to converge from identity;
* with ``ATT_ACC_COMP`` it removes the vehicle's own acceleration (from the position estimate)
  from the specific force before the correction step: in accelerated flight the accelerometer
  otherwise pulls the estimate toward the thrust axis (PX4 attitude_estimator_q does the same);
* yaw is flagged invalid in the IMU-only variant, so controllers hold yaw *rate*, as the paper does;
* an accelerometer the sensor monitor declared failed (``sensors_status``) is not used: the
  attitude runs on the gyro alone while the commander lands.

It publishes the attitude first and the rates second: the attitude controller (triggered by the
attitude) then writes the rate setpoint that the rate controller (triggered by the rates) uses
in the same pass.
"""

from __future__ import annotations

import math

from mavfc.lib.madgwick import AHRS_FILTERS
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import VehicleAngularVelocity, VehicleAttitude, new_record
from mavfc.params import Param

_ALGOS = tuple(AHRS_FILTERS)
_ZERO3 = (0.0, 0.0, 0.0)
_isfinite = math.isfinite


class AhrsModule(Module):
    NAME = "ahrs"
    TRIGGER = "sensor_imu"
    SUBSCRIBES = ("sensor_mag", "vehicle_local_position", "sensors_status")
    PUBLISHES = ("vehicle_attitude", "vehicle_angular_velocity")
    PARAMS = (
        Param("ATT_ALGO", 0, 0, len(_ALGOS) - 1, "int", "", "AHRS filter: " +
              ", ".join(f"{i} = {n}" for i, n in enumerate(_ALGOS))),
        Param("ATT_BETA", 0.05, 0.0, 2.0, unit="", description="Madgwick gain (accelerometer/magnetometer trust)"),
        Param("ATT_ZETA", 0.01, 0.0, 1.0, unit="", description="Madgwick gyro-bias gain (0 = no bias estimate)"),
        Param("ATT_MAG_EN", 1, 0, 1, "int", "", "Use the magnetometer (MARG variant) when one is present"),
        Param("ATT_MAG_DECL", 0.0, -180.0, 180.0, unit="deg", description="Magnetic declination (east +): "
              "turns the MARG heading from magnetic to true north"),
        Param("ATT_ACC_COMP", 1, 0, 1, "int", "", "Compensate accelerometer for the vehicle's own acceleration"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_sub = self.sub("sensor_imu")
        self._mag_sub = self.sub("sensor_mag")
        self._sensors_sub = self.sub("sensors_status")
        self._lpos_sub = self.sub("vehicle_local_position")
        self._lpos_t = self._lpos_sub.live  # gyro-rate path: attribute reads, not calls
        self._sensors_t = self._sensors_sub.live
        # the trigger and the magnetometer: their topics and the generation last handled
        self._imu_t, self._imu_seen = self._imu_sub.live, 0
        self._mag_t, self._mag_seen = self._mag_sub.live, 0
        self._att_pub = self.pub("vehicle_attitude")
        self._rates_pub = self.pub("vehicle_angular_velocity")
        self._filter = None
        self._algo = -1
        self._last_sample_us = -1
        self._mag = None
        self._decl_w, self._decl_z = 1.0, 0.0
        # the last acceleration estimate (tuple object) and its rotation into magnetic NED
        self._comp_in: tuple[float, float, float] | None = None
        self._comp_mag = _ZERO3

    def on_params(self) -> None:
        algo = int(self.p("ATT_ALGO"))
        if algo != self._algo:
            old = self._filter
            self._filter = AHRS_FILTERS[_ALGOS[algo]](beta=self.p("ATT_BETA"), zeta=self.p("ATT_ZETA"))
            if old is not None:  # bumpless swap: hand over the attitude
                self._filter.q = old.q
            self._algo = algo
        self._filter.set_gains(self.p("ATT_BETA"), self.p("ATT_ZETA"))
        self._use_mag = bool(self.p("ATT_MAG_EN"))
        decl = math.radians(self.p("ATT_MAG_DECL"))
        self._decl_q = (math.cos(0.5 * decl), 0.0, 0.0, math.sin(0.5 * decl))  # rotation about world down
        self._decl_w, self._decl_z = self._decl_q[0], self._decl_q[3]  # its non-zero parts, for run()
        self._decl_cs = (math.cos(decl), math.sin(decl))
        self._comp_in = None  # the cached rotation below belongs to the old declination
        self._acc_comp = bool(self.p("ATT_ACC_COMP"))

    def run(self) -> None:
        # Gyro-rate path (every IMU sample): last values are read as topic attributes
        # (Subscription.live), constants are module globals, and the filter returns the attitude,
        # so the pass makes no call that is not work (measured with the replay bench).
        top = self._imu_t  # Subscription.update() inlined: new since the last run?
        g = top.generation
        if g == self._imu_seen:
            return
        self._imu_seen = g
        imu = top.last
        f = self._filter
        if self._use_mag:
            top = self._mag_t
            g = top.generation
            if g != self._mag_seen:
                self._mag_seen = g
                self._mag = top.last.field_frd_gauss
        t = imu.timestamp_sample_us
        last = self._last_sample_us
        if last < 0:
            f.init_from_accel(imu.accel_frd_m_s2, self._mag)
            self._last_sample_us = t
            return
        dt = (t - last) * 1e-6
        self._last_sample_us = t
        if not (0.0 < dt <= 0.05):
            dt = 0.004 if dt <= 0.0 else 0.05
        comp = _ZERO3
        if self._acc_comp:
            lpos = self._lpos_t.last
            if lpos is not None:
                comp = lpos.acceleration_ned_m_s2
        accel = imu.accel_frd_m_s2
        failed = self._sensors_t.last
        if failed is not None and failed.accel_present and not failed.accel_healthy:
            accel = _ZERO3  # declared failed: the norm gate then skips the correction (gyro only)
        mag = self._mag
        if mag is not None:
            if comp is self._comp_in:  # same estimate as last sample (it comes at 100 Hz, not 250)
                comp = self._comp_mag
            else:
                self._comp_in = comp if type(comp) is tuple else None  # a list could change in place
                cx, cy, cz = comp
                if cx or cy:  # true NED -> the filter's magnetic NED (rotate by -declination)
                    c, sn = self._decl_cs
                    comp = (c * cx + sn * cy, c * cy - sn * cx, cz)
                self._comp_mag = comp
            q = f.update_marg(imu.gyro_frd_rad_s, accel, mag, dt, comp)
            yaw_valid = True
            az = self._decl_z
            if az:  # the filter's world is magnetic NED; publish true NED
                aw = self._decl_w  # frames.q_mul(decl_q, q) with decl_q = (aw, 0, 0, az), inlined
                bw, bx, by, bz = q
                q = (aw * bw - az * bz, aw * bx - az * by, aw * by + az * bx, aw * bz + az * bw)
        else:
            q = f.update_imu(imu.gyro_frd_rad_s, accel, dt, comp)
            yaw_valid = False
        if not _isfinite(q[0] + q[1] + q[2] + q[3]):  # never publish NaN: restart from the accelerometer
            f.init_from_accel(imu.accel_frd_m_s2, self._mag)
            return
        now = imu.timestamp_us  # same synchronous pass as the sample's publication
        self._att_pub.publish(new_record(VehicleAttitude, (now, t, q, yaw_valid)))
        self._rates_pub.publish(new_record(VehicleAngularVelocity, (now, t, f.rates)))
