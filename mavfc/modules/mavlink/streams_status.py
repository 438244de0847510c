"""Identity and health telemetry: HEARTBEAT, AUTOPILOT_VERSION, PROTOCOL_VERSION, SYSTEM_TIME,
SYS_STATUS, EXTENDED_SYS_STATE, BATTERY_STATUS, VIBRATION and FLIGHT_INFORMATION."""

from __future__ import annotations

from typing import Any

from mavfc.modules.mavlink.modes import NAV_BASE_FLAGS, px4_custom_mode
from mavfc.modules.mavlink.streams_base import CAPABILITIES, Encoder, M, clamp_int
from mavfc.modules.mavlink.streams_base import fresh as _fresh
from mavfc.msgs import NavState


class Heartbeat(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_HEARTBEAT
    TOPICS = ("vehicle_status",)

    def build(self) -> Any:
        st = self.ctx.latest("vehicle_status")
        if st is None:
            nav, armed, status = NavState.MANUAL, False, M.MAV_STATE_BOOT
        else:
            nav, armed = st.nav_state, st.armed
            status = M.MAV_STATE_CRITICAL if st.failsafe else (M.MAV_STATE_ACTIVE if armed else M.MAV_STATE_STANDBY)
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | NAV_BASE_FLAGS.get(nav, 0)
        if armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base,
                                           px4_custom_mode(nav), status, 3)

    def change_key(self) -> Any:
        st = self.ctx.latest("vehicle_status")
        return None if st is None else (st.armed, int(st.nav_state), st.failsafe)


class AutopilotVersion(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION

    def build(self) -> Any:
        ident = self.ctx.identity
        major, minor, patch = ident.custom_version
        custom = [patch & 0xFF, minor & 0xFF, major & 0xFF, 0, 0, 0, 0, 0]
        hw = ident.hardware_uid[:18]
        # the board's id as it is (uid: its first 8 bytes; uid2: all of it, zero-padded), else ours + sysid
        uid = int.from_bytes(hw[:8].ljust(8, b"\0"), "big") if hw else (ident.uid & ~0xFF) | (self.ctx.sysid & 0xFF)
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES | self.ctx.extra_capabilities, ident.flight_sw_version, ident.flight_sw_version, 0, 0,
            custom, [0] * 8, [0] * 8, ident.vendor_id, ident.product_id, uid, list(hw.ljust(18, b"\0")))


class ProtocolVersion(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_PROTOCOL_VERSION

    def build(self) -> Any:
        return M.MAVLink_protocol_version_message(200, 100, 200, [0] * 8, [0] * 8)


class SystemTime(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_SYSTEM_TIME

    def build(self) -> Any:
        unix = self.ctx.unix_clock.now_us() if self.ctx.unix_clock is not None else 0
        return M.MAVLink_system_time_message(max(0, int(unix)), self.ctx.boot_ms())


# DeviceHealth.name (without its instance) -> SYS_STATUS bits for instance 0 and instance 1.
_DEVICE_BITS: dict[str, tuple[int, int]] = {
    "imu": (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
            M.MAV_SYS_STATUS_SENSOR_3D_GYRO2 | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL2),
    "gyro": (M.MAV_SYS_STATUS_SENSOR_3D_GYRO, M.MAV_SYS_STATUS_SENSOR_3D_GYRO2),
    "accel": (M.MAV_SYS_STATUS_SENSOR_3D_ACCEL, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL2),
    "mag": (M.MAV_SYS_STATUS_SENSOR_3D_MAG, M.MAV_SYS_STATUS_SENSOR_3D_MAG2),
    "baro": (M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, 0),
    "gps": (M.MAV_SYS_STATUS_SENSOR_GPS, 0),
    "motors": (M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS, 0),
}
_GEOFENCE = M.MAV_SYS_STATUS_GEOFENCE
_DATA_BITS = (_DEVICE_BITS["imu"][0] | _DEVICE_BITS["mag"][0] | _DEVICE_BITS["baro"][0] | _DEVICE_BITS["gps"][0]
              | _DEVICE_BITS["motors"][0])


# sensors_status (the sensor monitor's verdict on each sensor's data) -> the SYS_STATUS bit it clears.
_MONITOR_BITS = (("gyro", M.MAV_SYS_STATUS_SENSOR_3D_GYRO), ("accel", M.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
                 ("mag", M.MAV_SYS_STATUS_SENSOR_3D_MAG), ("baro", M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE))


def _device_bits(name: str) -> int:
    stem = name.rstrip("0123456789")
    instance = int(name[len(stem):] or 0)
    bits = _DEVICE_BITS.get(stem, (0, 0))
    return bits[instance] if instance < 2 else 0


class SysStatus(Encoder):
    """Present / enabled / healthy bits that tell the truth.

    * Devices: from the HAL's ``sensor_health`` when it is published (present, enabled and healthy
      as the driver sees them, and healthy only while the data is also fresh); without it, a sensor
      is present and enabled once its data has been seen, healthy while fresh.
    * Geofence: present when a fence is stored or a GF_MAX_* limit acts, enabled when GF_ACTION
      acts on a limit or a stored fence (``vehicle_status.geofence_enabled``), and healthy unless
      breached (``vehicle_status.geofence_breached``: outside the fence or a limit). Health
      must be set when there is no breach, fence or not: MAVProxy starts from "healthy" and
      announces "fence breach" the first time the bit reads 0.
    * Sensor data: the sensor monitor's ``sensors_status`` clears the health bit of a gyro,
      accelerometer, magnetometer or baro it declared failed (stalled, stale, implausible,
      inconsistent), and the AHRS bit while the gyro is failed; a device seen only by it is present.
    """

    MSG_ID = M.MAVLINK_MSG_ID_SYS_STATUS
    TOPICS = ("sensor_imu", "sensor_mag", "sensor_baro", "sensor_gps", "vehicle_attitude",
              "vehicle_status", "battery_status", "actuator_motors", "sensor_health", "vehicle_visual_odometry",
              "sensors_status")
    _DATA = (("sensor_imu", _DEVICE_BITS["imu"][0], 200_000), ("sensor_mag", _DEVICE_BITS["mag"][0], 1_000_000),
             ("sensor_baro", _DEVICE_BITS["baro"][0], 1_000_000),
             ("actuator_motors", _DEVICE_BITS["motors"][0], 1_000_000))

    def build(self) -> Any:
        c, now = self.ctx, self.ctx.now_us()
        present = enabled = health = 0
        fresh = 0
        for topic, bit, age in self._DATA:
            m = c.latest(topic)
            if m is not None:
                present |= bit
                if _fresh(m, now, age):
                    fresh |= bit
        gps = c.latest("sensor_gps")
        if gps is not None:
            present |= M.MAV_SYS_STATUS_SENSOR_GPS
            if _fresh(gps, now, 2_000_000) and gps.fix_type >= 3:
                fresh |= M.MAV_SYS_STATUS_SENSOR_GPS
        enabled, health = present, fresh
        devices = c.latest("sensor_health")
        if devices is not None:  # the drivers' own view replaces "data seen"
            present = enabled = health = 0
            for d in devices.devices:
                bit = _device_bits(d.name)
                present |= bit if d.present else 0
                enabled |= bit if d.enabled else 0
                watched = bit & _DATA_BITS  # a device whose data we also see must be fresh too
                if d.present and d.healthy and fresh & watched == watched:
                    health |= bit
        verdict = c.latest("sensors_status")
        gyro_failed = False
        if verdict is not None:  # the sensor monitor judged the data: a failed sensor is not healthy
            for name, bit in _MONITOR_BITS:
                if getattr(verdict, f"{name}_present"):
                    present |= bit
                    enabled |= bit
                    if not getattr(verdict, f"{name}_healthy"):
                        health &= ~bit
            gyro_failed = verdict.failed("gyro")
        vision = c.latest("vehicle_visual_odometry")  # MAVSDK's local-position health accepts it
        if vision is not None:
            present |= M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
            enabled |= M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
            if _fresh(vision, now, 500_000):
                health |= M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        att = c.latest("vehicle_attitude")
        if att is not None:
            present |= M.MAV_SYS_STATUS_AHRS
            enabled |= M.MAV_SYS_STATUS_AHRS
            if _fresh(att, now, 200_000) and not gyro_failed:  # an attitude integrated from a failed gyro
                health |= M.MAV_SYS_STATUS_AHRS
        store = c.mission  # only a store that keeps fences has items(FENCE)
        has_fences = getattr(store, "capabilities", 0) & M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        fence_stored = bool(has_fences and store.items(1))
        st = c.latest("vehicle_status")
        if fence_stored or (st is not None and st.geofence_enabled):
            present |= _GEOFENCE
        if st is not None and st.geofence_enabled:
            enabled |= _GEOFENCE
        if st is None or not st.geofence_breached:
            health |= _GEOFENCE
        bat = c.latest("battery_status")
        volt_mv, cur_ca, remaining = 0xFFFF, -1, -1
        if bat is not None:
            present |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            enabled |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            if _fresh(bat, now, 5_000_000):
                health |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            volt_mv = clamp_int(bat.voltage_v * 1000.0, 0, 0xFFFE, 0xFFFF)
            cur_ca = clamp_int(bat.current_a * 100.0, -1, 0x7FFF, -1)
            remaining = clamp_int(bat.remaining_frac * 100.0, 0, 100, -1)
        if st is not None:
            present |= M.MAV_SYS_STATUS_PREARM_CHECK
            enabled |= M.MAV_SYS_STATUS_PREARM_CHECK
            if st.prearm_ok:
                health |= M.MAV_SYS_STATUS_PREARM_CHECK
        errors, drop_cpct = c.comm_stats()
        return M.MAVLink_sys_status_message(present, enabled, health, 0, volt_mv, cur_ca, remaining,
                                            clamp_int(drop_cpct, 0, 10000), clamp_int(errors, 0, 0xFFFF),
                                            0, 0, 0, 0, 0, 0, 0)


class ExtendedSysState(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
    TOPICS = ("vehicle_land_detected", "vehicle_status")

    def landed_state(self) -> int:
        st = self.ctx.latest("vehicle_status")
        ld = self.ctx.latest("vehicle_land_detected")
        if st is None:
            return M.MAV_LANDED_STATE_UNDEFINED
        if not st.armed:
            return M.MAV_LANDED_STATE_ON_GROUND
        if ld is None:
            return M.MAV_LANDED_STATE_UNDEFINED
        if ld.landed:
            return M.MAV_LANDED_STATE_ON_GROUND
        if st.nav_state == NavState.AUTO_TAKEOFF:
            return M.MAV_LANDED_STATE_TAKEOFF
        if st.nav_state in (NavState.AUTO_LAND, NavState.AUTO_DESCEND):
            return M.MAV_LANDED_STATE_LANDING
        return M.MAV_LANDED_STATE_IN_AIR

    def build(self) -> Any:
        # vtol_state must stay UNDEFINED for a quad: anything else makes MAVSDK's Action think VTOL.
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, self.landed_state())

    def change_key(self) -> Any:
        return self.landed_state()


class BatteryStatus(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_BATTERY_STATUS
    TOPICS = ("battery_status",)

    def build(self) -> Any:
        b = self.ctx.latest("battery_status")
        if b is None:
            return None
        volts = [clamp_int(b.voltage_v * 1000.0, 0, 0xFFFE, 0xFFFF)] + [0xFFFF] * 9
        rem = clamp_int(b.remaining_frac * 100.0, 0, 100, -1)
        charge = (M.MAV_BATTERY_CHARGE_STATE_OK if rem < 0 or rem > 25 else
                  M.MAV_BATTERY_CHARGE_STATE_LOW if rem > 15 else M.MAV_BATTERY_CHARGE_STATE_CRITICAL)
        return M.MAVLink_battery_status_message(
            0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 0x7FFF, volts,
            clamp_int(b.current_a * 100.0, -1, 0x7FFF, -1), clamp_int(b.discharged_mah, 0, 2**31 - 1, -1),
            -1, rem, 0, charge, [0] * 4, 0, 0)


class Vibration(Encoder):
    """VIBRATION (241) as PX4 fills it from vehicle_imu_status: x = gyro coning (rad^2/s^2),
    y = gyro vibration (rad/s), z = accelerometer vibration (m/s^2), clipping_0 = the first IMU's
    clipped samples on all axes since boot (there is no second or third IMU to report)."""

    MSG_ID = M.MAVLINK_MSG_ID_VIBRATION
    TOPICS = ("vehicle_imu_status",)

    def build(self) -> Any:
        st = self.ctx.latest("vehicle_imu_status")
        if st is None:
            return None
        clipped = clamp_int(sum(st.accel_clipping), 0, 2**32 - 1)
        return M.MAVLink_vibration_message(st.timestamp_sample_us, st.gyro_coning_rad2_s2, st.gyro_vibration_rad_s,
                                           st.accel_vibration_m_s2, clipped, 0, 0)


class FlightInformation(Encoder):
    """FLIGHT_INFORMATION (264), on request (MAVSDK's ``info.subscribe_flight_information`` asks
    for it), as PX4 fills it: the arming and takeoff times on the boot clock in microseconds
    (PX4 sends ``vehicle_status.armed_time`` / ``takeoff_time`` in the ``*_utc`` fields; 0 = not
    armed / not yet in the air) and the flight number (``COM_FLIGHT_UUID``, the commander's, in
    ``vehicle_status``)."""

    MSG_ID = M.MAVLINK_MSG_ID_FLIGHT_INFORMATION
    TOPICS = ("vehicle_status",)

    def build(self) -> Any:
        st = self.ctx.latest("vehicle_status")
        if st is None:
            return None
        armed_us = st.arming_time_us if st.armed else 0
        takeoff_us = st.takeoff_time_us if st.armed else 0
        return M.MAVLink_flight_information_message(self.ctx.boot_ms(), armed_us, takeoff_us, max(st.flight_uuid, 0))
