"""Attitude, position and GPS telemetry: ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED,
GLOBAL_POSITION_INT, GPS_RAW_INT, HOME_POSITION, VFR_HUD, ALTITUDE, HIGHRES_IMU, DISTANCE_SENSOR, and
on request SCALED_IMU and SCALED_PRESSURE (MAVSDK's ``set_rate_scaled_imu``, ``scaled_pressure``).

Units on the wire are MAVLink's (mm, cm/s, cdeg, degE7); the bus is SI.
"""

from __future__ import annotations

import math
from typing import Any

from mavfc import frames
from mavfc.modules.mavlink.streams_base import INT32_MAX, NAN, Encoder, M, StreamContext, clamp_int


class Attitude(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_ATTITUDE
    TOPICS = ("vehicle_attitude", "vehicle_angular_velocity")

    def build(self) -> Any:
        att = self.ctx.latest("vehicle_attitude")
        if att is None:
            return None
        roll, pitch, yaw = frames.euler_from_q(att.q_wxyz)
        av = self.ctx.latest("vehicle_angular_velocity")
        p, q, r = av.rates_frd_rad_s if av is not None else (0.0, 0.0, 0.0)
        return M.MAVLink_attitude_message(self.ctx.boot_ms(), roll, pitch, yaw, p, q, r)


class AttitudeQuaternion(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
    TOPICS = ("vehicle_attitude", "vehicle_angular_velocity")

    def build(self) -> Any:
        att = self.ctx.latest("vehicle_attitude")
        if att is None:
            return None
        w, x, y, z = att.q_wxyz
        av = self.ctx.latest("vehicle_angular_velocity")
        p, q, r = av.rates_frd_rad_s if av is not None else (0.0, 0.0, 0.0)
        return M.MAVLink_attitude_quaternion_message(self.ctx.boot_ms(), w, x, y, z, p, q, r, [0.0] * 4)


class LocalPositionNed(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    TOPICS = ("vehicle_local_position",)

    def build(self) -> Any:
        lp = self.ctx.latest("vehicle_local_position")
        if lp is None:
            return None
        x, y, z = lp.position_ned_m
        vx, vy, vz = lp.velocity_ned_m_s
        return M.MAVLink_local_position_ned_message(self.ctx.boot_ms(), x, y, z, vx, vy, vz)


def heading_rad(ctx: StreamContext) -> float:
    lp = ctx.latest("vehicle_local_position")
    if lp is not None and math.isfinite(lp.heading_rad):
        return lp.heading_rad
    att = ctx.latest("vehicle_attitude")
    if att is not None and att.yaw_valid:
        return frames.euler_from_q(att.q_wxyz)[2]
    return NAN


def global_position(ctx: StreamContext) -> tuple[float, float, float] | None:
    """(lat, lon, alt AMSL) of the estimate, or None without a valid local origin."""
    lp = ctx.latest("vehicle_local_position")
    if lp is None or not lp.xy_valid:
        return None
    if not (math.isfinite(lp.ref_lat_deg) and math.isfinite(lp.ref_lon_deg) and math.isfinite(lp.ref_alt_amsl_m)):
        return None
    if not all(math.isfinite(v) for v in lp.position_ned_m):
        return None
    return frames.local_ned_to_global(lp.position_ned_m, lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m)


class GlobalPositionInt(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    TOPICS = ("vehicle_local_position", "home_position", "vehicle_attitude")

    def build(self) -> Any:
        g = global_position(self.ctx)
        if g is None:
            return None
        lat, lon, alt = g
        lp = self.ctx.latest("vehicle_local_position")
        home = self.ctx.latest("home_position")
        rel = alt - home.alt_amsl_m if home is not None and home.valid else math.nan
        if not math.isfinite(rel):  # no home, or a home set before the estimate had a geodetic origin
            rel = -(lp.position_ned_m[2] - (home.position_ned_m[2] if home is not None and home.valid else 0.0))
        vx, vy, vz = lp.velocity_ned_m_s
        hdg = heading_rad(self.ctx)
        hdg_cdeg = clamp_int(math.degrees(hdg) % 360.0 * 100.0, 0, 35999, 0xFFFF) if math.isfinite(hdg) else 0xFFFF
        i32 = INT32_MAX
        return M.MAVLink_global_position_int_message(
            self.ctx.boot_ms(), clamp_int(lat * 1e7, -i32, i32), clamp_int(lon * 1e7, -i32, i32),
            clamp_int(alt * 1000.0, -i32, i32), clamp_int(rel * 1000.0, -i32, i32),
            clamp_int(vx * 100.0, -32767, 32767, 0), clamp_int(vy * 100.0, -32767, 32767, 0),
            clamp_int(vz * 100.0, -32767, 32767, 0), hdg_cdeg)


class GpsRawInt(Encoder):
    """GPS_RAW_INT as PX4 fills it and MAVSDK's ``raw_gps`` reads it: ``eph``/``epv`` are the
    receiver's DOPs x100 (MAVSDK's hdop/vdop); ``h_acc``/``v_acc``/``vel_acc``/``hdg_acc`` its own
    1-sigma accuracies (mm, mm/s, degE5); ``alt_ellipsoid`` the WGS-84 height (mm). What the receiver
    does not report goes out as the field's "unknown": UINT16_MAX for a DOP, 0 for the others."""

    MSG_ID = M.MAVLINK_MSG_ID_GPS_RAW_INT
    TOPICS = ("sensor_gps",)

    def build(self) -> Any:
        g = self.ctx.latest("sensor_gps")
        if g is None:
            return None
        vn, ve, _ = g.vel_ned_m_s
        speed = math.hypot(vn, ve) if math.isfinite(vn) and math.isfinite(ve) else NAN
        cog = clamp_int(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0, 0, 35999, 0xFFFF) \
            if math.isfinite(speed) and speed > 0.1 else 0xFFFF
        i32, u32 = INT32_MAX, 2**32 - 1
        hdg_acc = math.degrees(g.heading_acc_rad) * 1e5
        return M.MAVLink_gps_raw_int_message(
            g.timestamp_sample_us, clamp_int(g.fix_type, 0, 8), clamp_int(g.lat_deg * 1e7, -i32, i32, 0),
            clamp_int(g.lon_deg * 1e7, -i32, i32, 0), clamp_int(g.alt_amsl_m * 1000.0, -i32, i32, 0),
            clamp_int(g.hdop * 100.0, 0, 0xFFFE, 0xFFFF), clamp_int(g.vdop * 100.0, 0, 0xFFFE, 0xFFFF),
            clamp_int(speed * 100.0, 0, 0xFFFE, 0xFFFF), cog, clamp_int(g.satellites, 0, 254, 255),
            clamp_int(g.alt_ellipsoid_m * 1000.0, -i32, i32, 0), clamp_int(g.eph_m * 1000.0, 0, u32, 0),
            clamp_int(g.epv_m * 1000.0, 0, u32, 0), clamp_int(g.speed_acc_m_s * 1000.0, 0, u32, 0),
            clamp_int(hdg_acc, 0, u32, 0), 0)


class HomePosition(Encoder):
    """HOME_POSITION once home has a geodetic position (PX4 sends it only with ``valid_hpos``).
    A home known only in the local frame (set before the GPS origin existed, or indoors without
    one) is not sent at all: NaN would travel as INT32_MIN degrees, which clients show."""

    MSG_ID = M.MAVLINK_MSG_ID_HOME_POSITION
    TOPICS = ("home_position",)

    def build(self) -> Any:
        h = self.ctx.latest("home_position")
        if h is None or not h.valid:
            return None
        x, y, z = h.position_ned_m
        if not all(math.isfinite(v) for v in (h.lat_deg, h.lon_deg, h.alt_amsl_m, x, y, z)) \
                or abs(h.lat_deg) > 90.0 or abs(h.lon_deg) > 180.0:
            return None
        i32 = INT32_MAX
        # q: the home heading as a yaw-only rotation, as PX4 sends it (identity when none is known)
        yaw = h.yaw_rad if math.isfinite(h.yaw_rad) else 0.0
        q = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
        return M.MAVLink_home_position_message(
            clamp_int(h.lat_deg * 1e7, -i32, i32), clamp_int(h.lon_deg * 1e7, -i32, i32),
            clamp_int(h.alt_amsl_m * 1000.0, -i32, i32, 0), x, y, z, q, 0.0, 0.0, 0.0,
            h.timestamp_us)

    def change_key(self) -> Any:
        h = self.ctx.latest("home_position")
        return None if h is None else (h.lat_deg, h.lon_deg, h.alt_amsl_m, h.position_ned_m, h.valid,
                                      h.yaw_rad if math.isfinite(h.yaw_rad) else None)


class VfrHud(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_VFR_HUD
    TOPICS = ("vehicle_local_position", "actuator_motors", "vehicle_attitude")

    def build(self) -> Any:
        lp = self.ctx.latest("vehicle_local_position")
        if lp is None:
            return None
        vn, ve, vd = lp.velocity_ned_m_s
        gs = math.hypot(vn, ve)
        g = global_position(self.ctx)
        alt = g[2] if g is not None else -lp.position_ned_m[2]
        hdg = heading_rad(self.ctx)
        heading = clamp_int(math.degrees(hdg) % 360.0, 0, 359, 0) if math.isfinite(hdg) else 0
        am = self.ctx.latest("actuator_motors")
        throttle = clamp_int(100.0 * sum(am.control) / len(am.control), 0, 100, 0) if am is not None and am.armed else 0
        return M.MAVLink_vfr_hud_message(gs, gs, heading, throttle, alt, -vd)


class Altitude(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_ALTITUDE
    TOPICS = ("vehicle_local_position", "sensor_baro", "home_position")

    def build(self) -> Any:
        lp = self.ctx.latest("vehicle_local_position")
        if lp is None:
            return None
        g = global_position(self.ctx)
        amsl = g[2] if g is not None else NAN
        baro = self.ctx.latest("sensor_baro")
        mono = baro.altitude_amsl_m if baro is not None else amsl
        home = self.ctx.latest("home_position")
        rel = amsl - home.alt_amsl_m if home is not None and home.valid and math.isfinite(amsl) \
            else -lp.position_ned_m[2]
        clearance = lp.dist_bottom_m if lp.dist_bottom_valid else NAN  # rangefinder height above ground
        return M.MAVLink_altitude_message(lp.timestamp_us, mono, amsl, -lp.position_ned_m[2], rel, NAN, clearance)


class DistanceSensor(Encoder):
    """DISTANCE_SENSOR (132) from the rangefinder's ``distance_sensor``, as PX4 streams it (QGC's
    rangefinder value, MAVSDK ``telemetry.distance_sensor()``). Nothing goes out without a
    rangefinder. Distances in cm; PX4's quality (-1 unknown, 0 invalid, 1..100) becomes MAVLink's
    (0 unknown, 1 invalid, 2..100); the variance in cm^2, 255 = unknown."""

    MSG_ID = M.MAVLINK_MSG_ID_DISTANCE_SENSOR
    TOPICS = ("distance_sensor",)

    def build(self) -> Any:
        r = self.ctx.latest("distance_sensor")
        if r is None:
            return None
        q = r.signal_quality
        quality = 0 if q < 0 else 1 if q == 0 else clamp_int(q, 2, 100)
        return M.MAVLink_distance_sensor_message(
            self.ctx.boot_ms(), clamp_int(r.min_distance_m * 100.0, 0, 65535),
            clamp_int(r.max_distance_m * 100.0, 0, 65535), clamp_int(r.current_distance_m * 100.0, 0, 65535, 65535),
            M.MAV_DISTANCE_SENSOR_LASER, 0, clamp_int(r.orientation, 0, 255),
            clamp_int(r.variance_m2 * 1e4, 0, 254, 255), 0.0, 0.0, (0.0, 0.0, 0.0, 0.0), quality)


class HighresImu(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_HIGHRES_IMU
    TOPICS = ("sensor_imu", "sensor_mag", "sensor_baro")

    def build(self) -> Any:
        imu = self.ctx.latest("sensor_imu")
        if imu is None:
            return None
        ax, ay, az = imu.accel_frd_m_s2
        gx, gy, gz = imu.gyro_frd_rad_s
        updated = 0x3F
        mag = self.ctx.latest("sensor_mag")
        mx, my, mz = mag.field_frd_gauss if mag is not None else (NAN, NAN, NAN)
        if mag is not None:
            updated |= 0x1C0
        baro = self.ctx.latest("sensor_baro")
        if baro is not None:
            updated |= 0x200 | 0x800 | 0x1000
            p_hpa, p_alt, temp = baro.pressure_pa / 100.0, baro.altitude_amsl_m, baro.temperature_c
        else:
            p_hpa, p_alt, temp = NAN, NAN, imu.temperature_c
        return M.MAVLink_highres_imu_message(imu.timestamp_sample_us, ax, ay, az, gx, gy, gz, mx, my, mz,
                                             p_hpa, 0.0, p_alt, temp, updated, 0)


def _cdeg_c(temp_c: float) -> int:
    """A temperature in cdegC as SCALED_IMU / SCALED_PRESSURE carry it: 0 = unknown, so 0 degC is 1."""
    if not math.isfinite(temp_c):
        return 0
    return clamp_int(temp_c * 100.0, -32768, 32767) or 1


class ScaledImu(Encoder):
    """SCALED_IMU (26): the first IMU in mG, mrad/s and mgauss, body FRD (PX4 streams it on request)."""

    MSG_ID = M.MAVLINK_MSG_ID_SCALED_IMU
    TOPICS = ("sensor_imu", "sensor_mag")
    _MG = 1000.0 / 9.80665

    def build(self) -> Any:
        imu = self.ctx.latest("sensor_imu")
        if imu is None:
            return None
        acc = [clamp_int(a * self._MG, -32767, 32767) for a in imu.accel_frd_m_s2]
        gyro = [clamp_int(g * 1000.0, -32767, 32767) for g in imu.gyro_frd_rad_s]
        mag = self.ctx.latest("sensor_mag")
        mg = [clamp_int(m * 1000.0, -32767, 32767) for m in mag.field_frd_gauss] if mag is not None else [0, 0, 0]
        return M.MAVLink_scaled_imu_message(self.ctx.boot_ms(), *acc, *gyro, *mg, _cdeg_c(imu.temperature_c))


class ScaledPressure(Encoder):
    """SCALED_PRESSURE (29): the barometer; no airspeed sensor, so no differential pressure."""

    MSG_ID = M.MAVLINK_MSG_ID_SCALED_PRESSURE
    TOPICS = ("sensor_baro",)

    def build(self) -> Any:
        baro = self.ctx.latest("sensor_baro")
        if baro is None or not math.isfinite(baro.pressure_pa):
            return None
        return M.MAVLink_scaled_pressure_message(self.ctx.boot_ms(), baro.pressure_pa / 100.0, 0.0,
                                                 _cdeg_c(baro.temperature_c), 0)


class Odometry(Encoder):
    """ODOMETRY (331) out, as PX4 streams it on the API link: pose in LOCAL_NED, velocity and rates in
    the body (child frame BODY_FRD), covariances unknown (``[0]`` = NaN). A component the estimate
    does not hold (no horizontal aid yet) is NaN, and the quality is then 0 ("invalid")."""

    MSG_ID = M.MAVLINK_MSG_ID_ODOMETRY
    TOPICS = ("vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity")
    _UNKNOWN_COV = [NAN] + [0.0] * 20

    def build(self) -> Any:
        lp = self.ctx.latest("vehicle_local_position")
        att = self.ctx.latest("vehicle_attitude")
        if lp is None or att is None:
            return None
        q = att.q_wxyz
        x, y, z = lp.position_ned_m
        vn, ve, vd = lp.velocity_ned_m_s
        if not lp.xy_valid:
            x = y = vn = ve = NAN
        if not lp.z_valid:
            z = vd = NAN
        vx, vy, vz = frames.q_rotate_inv(q, (vn, ve, vd))
        av = self.ctx.latest("vehicle_angular_velocity")
        p, qq, r = av.rates_frd_rad_s if av is not None else (NAN, NAN, NAN)
        # MAVLink's quality: -1 "odometry failed", 0 "unknown" (the filter does not grade itself). The
        # reset_counter is the estimator's position resets (PX4 sends its EKF's), so a consumer can
        # tell a jump from motion.
        quality = 0 if lp.xy_valid or lp.z_valid else -1
        reset = (lp.xy_reset_counter + lp.z_reset_counter) & 0xFF
        return M.MAVLink_odometry_message(
            lp.timestamp_sample_us, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD, x, y, z, list(q), vx, vy, vz,
            p, qq, r, self._UNKNOWN_COV, self._UNKNOWN_COV, reset, M.MAV_ESTIMATOR_TYPE_AUTOPILOT, quality)
