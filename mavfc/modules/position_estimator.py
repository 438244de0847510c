"""Position estimator shell: IMU + AHRS attitude + GPS + barometer -> ``vehicle_local_position``,
so ``--feedback sensors`` flies without the simulator's truth position.

Per IMU sample it rotates the accelerometer (specific force, FRD) to NED with the latest
``vehicle_attitude`` and adds gravity, giving the kinematic acceleration that drives the
prediction of :class:`mavfc.lib.position_estimator.PositionKF` (the maths and the equations are
there). New baro and GPS samples are then fused; the local position is published at
``EST_POS_RATE_HZ`` (the rate the position controller runs at, shared with the truth estimator).

Why the rules around the filter:

* **origin**: the local NED frame is anchored at the first *good* GPS fix (3-D fix, at least
  ``EKF_REQ_NSATS`` satellites, ``eph <= EKF_REQ_EPH``, finite numbers); a poor fix is not fused
  at all, because one bad origin spoils the whole flight;
* **honest flags**: nothing is published until an attitude is known and a first aid (baro or
  GPS) has started a channel; ``z_valid`` comes with the first height aid, ``xy_valid`` with
  the first good fix, and both drop after ``EKF_NOAID_TOUT`` without an accepted aid. Fields of a
  channel that never started are 0, never NaN; ``ref_*`` stay NaN (the message's "unknown")
  until the origin exists;
* **never NaN, never crash**: non-finite samples are skipped (the lib counts them), an invalid
  attitude reuses the last good one, and a non-finite output is not published;
* it runs after the AHRS on the same ``sensor_imu`` (list order), so the attitude it uses is
  the one computed from this very sample;
* ``acceleration_ned_m_s2`` (read only by the AHRS, for ``ATT_ACC_COMP``) is
  :attr:`~mavfc.lib.position_estimator.PositionKF.acceleration_ahrs`: the IMU acceleration
  minus ``EKF_ACC_B_FEED`` of the horizontal bias. The AHRS then takes its tilt correction from
  this filter's bias state, and the share is that loop's gain (1 = the plain estimate, which
  rings; the property's docstring has the measurements).
"""

from __future__ import annotations

import math

from mavfc.frames import GRAVITY_M_S2, euler_from_q, global_to_local_ned, q_rotate
from mavfc.lib.position_estimator import POSITION_ESTIMATORS, PositionKF
from mavfc.lib.position_kf_state import PositionKfConfig
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.estimator_origin import accepted_origin, gps_good
from mavfc.modules.truth_estimator import EST_POS_RATE
from mavfc.msgs import VehicleLocalPosition
from mavfc.params import Param

_ALGOS = tuple(POSITION_ESTIMATORS)
_G = GRAVITY_M_S2
_isfinite = math.isfinite


class PositionEstimatorModule(Module):
    NAME = "position_estimator"
    TRIGGER = "sensor_imu"
    SUBSCRIBES = ("sensor_gps", "sensor_baro", "vehicle_attitude", "vehicle_command_accepted")
    PUBLISHES = ("vehicle_local_position",)
    PARAMS = (
        EST_POS_RATE,
        Param("EKF_ALGO", 0, 0, len(_ALGOS) - 1, "int", "", "Position estimator: " +
              ", ".join(f"{i} = {n}" for i, n in enumerate(_ALGOS))),
        Param("EKF_GPS_DELAY", 0.12, 0.0, 0.4, unit="s", description="GPS latency: measurement time = arrival "
              "stamp - this (delay compensation)"),
        Param("EKF_GPS_P_NOISE", 0.3, 0.01, 10.0, unit="m", description="GPS horizontal position noise"),
        Param("EKF_GPS_V_NOISE", 0.1, 0.01, 5.0, unit="m/s", description="GPS horizontal velocity noise "
              "(vertical: x1.5)"),
        Param("EKF_GPS_Z_NOISE", 0.5, 0.01, 20.0, unit="m", description="GPS altitude noise (high: GPS "
              "altitude only steers the baro offset)"),
        Param("EKF_BARO_NOISE", 0.15, 0.01, 10.0, unit="m", description="Barometric altitude noise"),
        Param("EKF_ACC_NOISE", 0.3, 0.001, 10.0, unit="m/s^2/rtHz", description="Horizontal acceleration "
              "process noise density (accelerometer noise + attitude error)"),
        Param("EKF_ACC_Z_NOISE", 0.05, 0.001, 10.0, unit="m/s^2/rtHz", description="Vertical acceleration "
              "process noise density"),
        Param("EKF_ACC_B_NOISE", 0.02, 0.0, 10.0, unit="m/s^3/rtHz", description="Vertical accelerometer "
              "bias random-walk density"),
        Param("EKF_ACCH_B_NOISE", 1.0, 0.0, 10.0, unit="m/s^3/rtHz", description="Horizontal bias random walk: "
              "the state absorbs g * AHRS tilt error"),
        Param("EKF_BARO_B_NOISE", 0.005, 0.0, 1.0, unit="m/s/rtHz", description="Baro offset random-walk "
              "density"),
        Param("EKF_ACC_B_FEED", 0.3, 0.0, 1.0, unit="", description="Share of the horizontal bias removed "
              "from the published acceleration: AHRS tilt-correction gain"),
        Param("EKF_GATE", 5.0, 1.0, 100.0, unit="SD", description="Innovation gate (standard deviations)"),
        Param("EKF_RESET_T", 2.0, 0.1, 60.0, unit="s", description="Aid rejected this long: reset to it "
              "(GPS position) or re-reference it (heights)"),
        Param("EKF_NOAID_TOUT", 5.0, 0.5, 60.0, unit="s", description="No accepted aid this long: the "
              "channel is flagged invalid"),
        Param("EKF_REQ_EPH", 3.0, 0.1, 100.0, unit="m", description="GPS fix used only with eph at most this"),
        Param("EKF_REQ_NSATS", 6, 0, 50, "int", "", "GPS fix used only with at least this many satellites"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_sub = self.sub("sensor_imu")
        self._gps_sub = self.sub("sensor_gps")
        self._baro_sub = self.sub("sensor_baro")
        self._att_sub = self.sub("vehicle_attitude")
        self._cmd_sub = self.sub("vehicle_command_accepted")  # SET_GPS_GLOBAL_ORIGIN
        self._lpos_pub = self.pub("vehicle_local_position")
        self._algo = 0
        self.est: PositionKF = POSITION_ESTIMATORS[_ALGOS[0]]()  # public: tests and logs read its counters
        self._q: tuple[float, float, float, float] | None = None
        self._ref_lat = self._ref_lon = math.nan
        self._next_pub_us = 0
        self.gps_poor = 0  # fixes not fused for quality (no 3-D fix, few satellites, large eph)

    def on_params(self) -> None:
        p = self.p
        cfg = PositionKfConfig(
            gps_delay_s=p("EKF_GPS_DELAY"), gps_pos_noise_m=p("EKF_GPS_P_NOISE"),
            gps_vel_noise_m_s=p("EKF_GPS_V_NOISE"), gps_alt_noise_m=p("EKF_GPS_Z_NOISE"),
            baro_noise_m=p("EKF_BARO_NOISE"), acc_noise=p("EKF_ACC_NOISE"), acc_noise_z=p("EKF_ACC_Z_NOISE"),
            acc_bias_noise=p("EKF_ACC_B_NOISE"), acc_bias_h_noise=p("EKF_ACCH_B_NOISE"),
            baro_bias_noise=p("EKF_BARO_B_NOISE"), gate_sigma=p("EKF_GATE"), reset_timeout_s=p("EKF_RESET_T"),
            noaid_timeout_s=p("EKF_NOAID_TOUT"), acc_bias_feed=p("EKF_ACC_B_FEED"))
        algo = int(p("EKF_ALGO"))
        if algo != self._algo:  # a new strategy starts afresh (the origin is kept); one entry today
            self.est = POSITION_ESTIMATORS[_ALGOS[algo]](cfg)
            self._algo = algo
        else:
            self.est.configure(cfg)
        self._pub_period_us = int(1e6 / p("EST_POS_RATE_HZ"))
        self._req_eph = p("EKF_REQ_EPH")
        self._req_nsats = int(p("EKF_REQ_NSATS"))

    def run(self) -> None:
        imu = self._imu_sub.update()
        if imu is None:
            return
        att = self._att_sub.latest()
        if att is not None:
            q = att.q_wxyz
            if _isfinite(q[0] + q[1] + q[2] + q[3]):
                self._q = q
        q = self._q
        if q is None:
            return  # no attitude yet: the accelerometer cannot be put in NED
        est = self.est
        t = imu.timestamp_sample_us
        if self._cmd_sub.updated():
            origin = accepted_origin(self._cmd_sub, est)
            if origin is not None:
                self._ref_lat, self._ref_lon = origin
        fx, fy, fz = q_rotate(q, imu.accel_frd_m_s2)
        est.predict(t, (fx, fy, fz + _G))
        baro = self._baro_sub.update()
        if baro is not None:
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
        if t < self._next_pub_us or not est.initialised:
            return
        self._next_pub_us = max(self._next_pub_us + self._pub_period_us, t)
        xy, z = est.xy_valid, est.z_valid
        (px, py, pz), (vx, vy, vz), (ax, ay, az) = est.position, est.velocity, est.acceleration_ahrs
        if not _isfinite(px + py + pz + vx + vy + vz + ax + ay + az):
            return
        yaw = euler_from_q(q)[2]
        self._lpos_pub.publish(VehicleLocalPosition(
            imu.timestamp_us, t, (px, py, pz), (vx, vy, vz), (ax, ay, az), yaw, xy, z,
            self._ref_lat, self._ref_lon, est.ref_alt_amsl_m if _isfinite(self._ref_lat) else math.nan))
