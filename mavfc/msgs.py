"""Every bus topic of mavfc as a small immutable typed record.

Conventions (they hold for every record below, so they are stated once):

* Every record starts with ``timestamp_us`` (when it was published, on the injected clock) and
  ``timestamp_sample_us`` (when the underlying sensor sample was taken). Controllers compute
  ``dt`` from ``timestamp_sample_us`` so jitter in publication does not become jitter in control.
* World frame is NED (x north, y east, z down, metres); body frame is FRD (x forward, y right,
  z down). Quaternions are Hamilton, ordered ``(w, x, y, z)`` and rotate body -> world (NED).
  The only frame conversions live in :mod:`mavfc.frames`.
* Units and frames are in the field names: ``_rad_s``, ``_m_s2``, ``_ned_m``, ``_frd``, ``_norm``
  (normalised, dimensionless).
* In setpoint records a NaN field means "not set" (PX4's convention): consumers test with
  ``math.isfinite`` and fall back to holding / the level below.

Records are ``typing.NamedTuple``: immutable (the bus hands the same object to every
subscriber, so immutability is what makes sharing safe) and about 2.5x cheaper to build than a
frozen slots dataclass (0.6 vs 1.5 us, architecture-anchors section 8), which matters on the
gyro-rate topics. ``TOPICS`` maps each topic name to its record type; one type may back several
topics (``vehicle_attitude`` and ``vehicle_attitude_groundtruth``).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

NAN = math.nan

#: ``new_record(RecordType, (every field, in order))``: the C ``tuple.__new__``, ~35 % cheaper than
#: ``RecordType(...)``; gyro-rate topics only (no defaults filled in; tests/sitl/test_fast_records.py).
new_record = tuple.__new__

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
VEC3_NAN: Vec3 = (NAN, NAN, NAN)
VEC3_ZERO: Vec3 = (0.0, 0.0, 0.0)


# --------------------------------------------------------------------------- enums


class NavState(IntEnum):
    """Flight mode as the commander owns it. Names follow PX4; the paper's modes map onto them:
    RATE = ACRO, ANGLE = STABILIZED, ANGLE + altitude hold = ALTCTL, POSITION = POSCTL,
    TRAJECTORY = AUTO_MISSION. Altitude hold inside ACRO is the ``alt_hold`` flag of
    :class:`VehicleStatus`."""

    MANUAL = 0
    ACRO = 1
    STABILIZED = 2
    ALTCTL = 3
    POSCTL = 4
    AUTO_TAKEOFF = 5
    AUTO_LOITER = 6
    AUTO_MISSION = 7
    AUTO_RTL = 8
    AUTO_LAND = 9
    OFFBOARD = 10
    AUTO_DESCEND = 11  # PX4 DESCEND: land without a position (level, constant descent rate)
    ORBIT = 12  # PX4's Orbit (MAV_CMD_DO_ORBIT); reported as POSCTL / ORBIT like PX4
    AUTO_FOLLOW_TARGET = 13  # PX4's Follow Me: follows FOLLOW_TARGET reports (MAVSDK follow_me)


class OffboardLevel(IntEnum):
    """Which setpoint an offboard / command-sender client streams (PX4 offboard_control_mode)."""

    NONE = 0
    POSITION = 1
    VELOCITY = 2
    ATTITUDE = 3
    RATES = 4


class CommandId(IntEnum):
    """What a vehicle command asks for, as the bus carries it. Our own numbers: MAV_CMD ids are
    wire numbers and are mapped to these only in the MAVLink module. The arguments of each command
    (``param1..param7`` of :class:`VehicleCommandAccepted`) keep the positions MAVLink gives them,
    already validated by the commander."""

    ARM_DISARM = 1
    SET_MODE = 2
    TAKEOFF = 3
    LAND = 4
    RETURN = 5
    REPOSITION = 6
    CHANGE_SPEED = 7
    SET_HOME = 8
    MISSION_START = 9
    SET_MISSION_CURRENT = 10
    REBOOT_SHUTDOWN = 11
    MOTOR_TEST = 12
    ACTUATOR_TEST = 13
    PREFLIGHT_CALIBRATION = 14
    INJECT_FAILURE = 15
    ORBIT = 16
    WAYPOINT = 17
    ROI_LOCATION = 18  # DO_SET_ROI_LOCATION (and DO_SET_ROI with MAV_ROI_LOCATION): param5..7 the location
    ROI_NONE = 19  # DO_SET_ROI_NONE (and DO_SET_ROI with MAV_ROI_NONE)
    SET_GLOBAL_ORIGIN = 20  # SET_GPS_GLOBAL_ORIGIN (a message): param5..7 the local origin's lat, lon, AMSL alt


class CommandResult(IntEnum):
    """Mirrors MAV_RESULT so the MAVLink module can forward it unchanged."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class FailureUnit(IntEnum):
    """INJECT_FAILURE param1 (mirrors MAVLink FAILURE_UNIT, as :class:`CommandResult` mirrors
    MAV_RESULT, so the injectors need no MAVLink import)."""

    SENSOR_GYRO = 0
    SENSOR_ACCEL = 1
    SENSOR_MAG = 2
    SENSOR_BARO = 3
    SENSOR_GPS = 4
    SENSOR_OPTICAL_FLOW = 5
    SENSOR_VIO = 6
    SENSOR_DISTANCE_SENSOR = 7
    SENSOR_AIRSPEED = 8
    SYSTEM_BATTERY = 100
    SYSTEM_MOTOR = 101
    SYSTEM_SERVO = 102
    SYSTEM_AVOIDANCE = 103
    SYSTEM_RC_SIGNAL = 104
    SYSTEM_MAVLINK_SIGNAL = 105


class FailureType(IntEnum):
    """INJECT_FAILURE param2 (mirrors MAVLink FAILURE_TYPE)."""

    OK = 0
    OFF = 1
    STUCK = 2
    GARBAGE = 3
    WRONG = 4
    SLOW = 5
    DELAYED = 6
    INTERMITTENT = 7


# --------------------------------------------------------------------------- sensors


class SensorImu(NamedTuple):
    """One IMU sample, SI units, FRD body frame, after scale/offset but before bias removal."""

    timestamp_us: int
    timestamp_sample_us: int
    gyro_frd_rad_s: Vec3
    accel_frd_m_s2: Vec3  # specific force: reads (0, 0, -9.81) level at rest
    temperature_c: float = NAN


class VehicleImuStatus(NamedTuple):
    """PX4's vibration metrics of the IMU (vehicle_imu_status), which VIBRATION reports: each a
    low-pass (0.99 / 0.01 per sample) of the change between consecutive samples, so steady motion
    reads ~0 and vibration above the control bandwidth reads high."""

    timestamp_us: int
    timestamp_sample_us: int
    accel_vibration_m_s2: float  # filtered |a[k] - a[k-1]|
    gyro_vibration_rad_s: float  # filtered |w[k] - w[k-1]|
    gyro_coning_rad2_s2: float  # filtered |w[k] x w[k-1]|
    accel_clipping: tuple[int, int, int]  # samples at the accelerometer's full scale since boot, per axis
    samples: int  # IMU samples seen since boot


class SensorMag(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    field_frd_gauss: Vec3


class SensorBaro(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    pressure_pa: float
    temperature_c: float
    altitude_amsl_m: float  # ISA altitude from pressure


class SensorGps(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: Vec3
    fix_type: int  # MAVLink GPS_FIX_TYPE (3 = 3D)
    satellites: int
    eph_m: float  # 1-sigma accuracies (PX4 eph / epv)
    epv_m: float
    alt_ellipsoid_m: float = NAN  # WGS-84 ellipsoid height; NaN fields = not reported by the receiver
    speed_acc_m_s: float = NAN  # PX4 s_variance_m_s
    heading_acc_rad: float = NAN  # PX4 c_variance_rad
    hdop: float = NAN
    vdop: float = NAN


class GpsInjectData(NamedTuple):
    """Corrections for the GPS receiver (RTCM from GPS_RTCM_DATA), written to it as they came (PX4's
    gps_inject_data). ``flags``: the MAVLink message's (fragment and sequence numbers)."""

    timestamp_us: int
    timestamp_sample_us: int
    data: bytes
    flags: int = 0


ROTATION_DOWNWARD_FACING = 25  # PX4 distance_sensor orientation = MAV_SENSOR_ROTATION_PITCH_270


class DistanceSensor(NamedTuple):
    """One rangefinder reading (PX4's ``distance_sensor``). ``current_distance_m`` is along the
    sensor's axis (a downward sensor on a tilted vehicle reads more than the height);
    ``signal_quality`` is PX4's: -1 unknown, 0 invalid, 1..100 (100 best). A reading outside
    [min, max] is invalid whatever its quality (the device reports its own limits)."""

    timestamp_us: int
    timestamp_sample_us: int
    current_distance_m: float
    min_distance_m: float
    max_distance_m: float
    variance_m2: float = NAN  # NaN: unknown (the estimator uses EKF2_RNG_NOISE)
    signal_quality: int = -1
    orientation: int = ROTATION_DOWNWARD_FACING


# --------------------------------------------------------------------------- estimates


class VehicleAttitude(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    q_wxyz: Quat  # body FRD -> world NED
    yaw_valid: bool = True  # False for the IMU-only AHRS: heading drifts, only yaw rate is controlled


class VehicleAngularVelocity(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    rates_frd_rad_s: Vec3  # bias-corrected body rates


class VehicleLocalPosition(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    position_ned_m: Vec3
    velocity_ned_m_s: Vec3
    acceleration_ned_m_s2: Vec3 = VEC3_ZERO
    heading_rad: float = NAN
    xy_valid: bool = True
    z_valid: bool = True
    ref_lat_deg: float = NAN  # origin of the local frame (home / EKF origin)
    ref_lon_deg: float = NAN
    ref_alt_amsl_m: float = NAN
    eph_m: float = NAN  # 1-sigma horizontal / vertical position accuracy (the filter's), NaN = unknown
    epv_m: float = NAN
    dist_bottom_m: float = NAN  # estimated height above the ground below (rangefinder), PX4's dist_bottom
    dist_bottom_valid: bool = False
    # PX4's reset reporting: the estimator jumped its position (a GPS reset, a new vision frame); a
    # held setpoint is shifted by the delta so the vehicle stays where it is
    xy_reset_counter: int = 0
    delta_xy_m: tuple[float, float] = (0.0, 0.0)
    z_reset_counter: int = 0
    delta_z_m: float = 0.0


class VehicleWind(NamedTuple):
    """Horizontal wind, the velocity of the air in NED, from the rotors' drag (PX4's vehicle_wind,
    sent as WIND_COV). ``variability_m_s``: RMS of the 1 Hz low-passed wind measurements about the
    estimate, i.e. how gusty it is (WIND_COV var_horiz)."""

    timestamp_us: int
    timestamp_sample_us: int
    wind_ne_m_s: tuple[float, float]
    variance_ne_m2_s2: tuple[float, float]  # the filter's
    variability_m_s: float
    fused: int  # drag measurements used since boot
    rejected: int  # drag measurements refused by the gate (or not finite) since boot


VISION_VELOCITY_LOCAL_NED, VISION_VELOCITY_BODY_FRD = 0, 1


class VehicleVisualOdometry(NamedTuple):
    """External vision / motion-capture pose in the local NED frame (MAVLink
    VISION_POSITION_ESTIMATE or ODOMETRY, converted to NED/FRD), an aid for indoor flight without
    GPS. NaN fields are "not measured"; ``position_variance_m2`` NaN = use ``EKF2_EVP_NOISE``."""

    timestamp_us: int
    timestamp_sample_us: int
    position_ned_m: Vec3
    q_wxyz: Quat = (NAN, NAN, NAN, NAN)  # body FRD -> local NED
    position_variance_m2: float = NAN
    velocity_m_s: Vec3 = VEC3_NAN  # ODOMETRY's velocity, in ``velocity_frame``
    velocity_frame: int = 0  # VISION_VELOCITY_LOCAL_NED or VISION_VELOCITY_BODY_FRD
    velocity_variance_m2_s2: float = NAN  # NaN = use EKF2_EVV_NOISE
    reset_counter: int = 0  # ODOMETRY's: a change means the vision frame was re-initialised


class VehicleLandDetected(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    landed: bool
    ground_contact: bool = False


# --------------------------------------------------------------------------- commander


class VehicleStatus(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    armed: bool
    nav_state: NavState
    alt_hold: bool = False  # paper's altitude hold inside RATE / ANGLE
    failsafe: bool = False
    arming_time_us: int = 0
    prearm_ok: bool = True
    geofence_enabled: bool = False  # GF_ACTION acts on a limit or a stored fence (SYS_STATUS "enabled")
    geofence_breached: bool = False  # outside a stored fence or GF_MAX_HOR_DIST / GF_MAX_VER_DIST now
    takeoff_time_us: int = 0  # when this flight left the ground (0: armed and not yet, or disarmed)
    flight_uuid: int = 0  # COM_FLIGHT_UUID: the number of the flight (counted up at every arming)


class VehicleControlMode(NamedTuple):
    """Flags every controller obeys (PX4 vehicle_control_mode). Controllers never decide the mode."""

    timestamp_us: int
    timestamp_sample_us: int
    armed: bool
    rates_enabled: bool
    attitude_enabled: bool
    altitude_enabled: bool
    position_enabled: bool
    velocity_enabled: bool = False


class VehicleCommand(NamedTuple):
    """A request for the commander, from MAVLink, the CLI, an experiment or another module (the
    navigator at the end of a mission, the mission protocol's set-current). Typed: ``command`` is our
    :class:`CommandId` and a mode is a :class:`NavState` in ``nav_state``; the MAVLink module has
    already turned wire numbers (MAV_CMD ids, custom-mode bytes, COMMAND_INT frames, relative
    altitudes) into these, so positions are degrees and altitudes AMSL metres. Only the commander
    reads this topic; everyone else acts on ``vehicle_command_accepted``."""

    timestamp_us: int
    timestamp_sample_us: int
    command: CommandId
    param1: float = NAN
    param2: float = NAN
    param3: float = NAN
    param4: float = NAN
    param5: float = NAN  # latitude (deg) where the command has a location
    param6: float = NAN  # longitude (deg)
    param7: float = NAN  # altitude AMSL (m)
    source_system: int = 0
    source_component: int = 0
    link_id: int = -1  # which MAVLink link it came in on (-1 = internal)
    request_id: int = 0  # the requester's tag, copied into the ack (0 = nobody waits for it)
    nav_state: NavState | None = None  # SET_MODE: the mode asked for (None = not given)
    # SET_MODE made by a mode itself (the navigator: takeoff done -> Hold, mission's RTL item ->
    # Return): applied only while that is still the mode, so it never undoes a newer choice (PX4
    # leaves takeoff for Hold only from takeoff). None = anyone's request, applied as it comes.
    from_nav_state: NavState | None = None


class VehicleCommandAck(NamedTuple):
    """The commander's one answer to one :class:`VehicleCommand` (``request_id`` copied)."""

    timestamp_us: int
    timestamp_sample_us: int
    command: CommandId
    result: CommandResult
    target_system: int = 0
    target_component: int = 0
    link_id: int = -1
    reason: str = ""
    request_id: int = 0


class VehicleCommandAccepted(NamedTuple):
    """A command the commander accepted (and answered ACCEPTED or IN_PROGRESS). The commander is the
    only module that decides commands; every other module acts on these records only, so a refused
    command changes nothing."""

    timestamp_us: int
    timestamp_sample_us: int
    command: CommandId
    param1: float = NAN
    param2: float = NAN
    param3: float = NAN
    param4: float = NAN
    param5: float = NAN
    param6: float = NAN
    param7: float = NAN
    source_system: int = 0
    source_component: int = 0
    nav_state: NavState | None = None  # SET_MODE: the mode now selected


class DeviceHealth(NamedTuple):
    """One sensor or actuator as the HAL sees it (SYS_STATUS present / enabled / healthy)."""

    name: str  # "imu", "baro", "mag", "gps", "motors" (a second one: "imu1", ...)
    chip: str  # "mpu6050", "bmp280", "qmc5883l", "hmc5883l", "ublox", "nmea", "pca9685", "sim", ...
    present: bool
    enabled: bool
    healthy: bool
    errors: int = 0  # bus errors counted since boot
    reason: str = ""  # why it is unhealthy, for the pre-arm STATUSTEXT ("no data for 0.5 s")


class SensorHealth(NamedTuple):
    """Every device's health at once (last value), published by the app's health monitor."""

    timestamp_us: int
    timestamp_sample_us: int
    devices: tuple[DeviceHealth, ...]


class SensorsStatus(NamedTuple):
    """The sensor monitor's verdict on each sensor's *data* (:mod:`mavfc.lib.sensor_checks`), beside
    the HAL's view of the devices (``sensor_health``). ``*_fault`` is "" while healthy, else PX4's
    voter flag ("TIMEOUT", "STALE", "ERR DNST") or "INCONSISTENT" (magnetometer field strength);
    a sensor never seen is not present (and not healthy)."""

    timestamp_us: int
    timestamp_sample_us: int
    gyro_present: bool = False
    gyro_healthy: bool = False
    gyro_fault: str = ""
    accel_present: bool = False
    accel_healthy: bool = False
    accel_fault: str = ""
    mag_present: bool = False
    mag_healthy: bool = False
    mag_fault: str = ""
    baro_present: bool = False
    baro_healthy: bool = False
    baro_fault: str = ""

    def failed(self, name: str) -> bool:
        """Present and declared failed (``name``: "gyro", "accel", "mag", "baro")."""
        return bool(getattr(self, f"{name}_present")) and not getattr(self, f"{name}_healthy")


# --------------------------------------------------------------------------- setpoints


class PilotSetpoint(NamedTuple):
    """The paper's "command sender" message: what the pilot (or a script) asks for in the current
    mode. Only the fields the mode uses are read; NaN = unset. RATE mode: ``rates_frd_rad_s`` +
    ``thrust_norm``; ANGLE: ``roll_rad``, ``pitch_rad``, ``yaw_rate_rad_s`` + ``thrust_norm``;
    altitude hold: ``altitude_m`` (height above the local origin, NaN = hold current);
    POSITION: ``position_ned_m`` and ``yaw_rad``."""

    timestamp_us: int
    timestamp_sample_us: int
    rates_frd_rad_s: Vec3 = VEC3_NAN
    roll_rad: float = NAN
    pitch_rad: float = NAN
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = NAN
    thrust_norm: float = NAN
    altitude_m: float = NAN
    position_ned_m: Vec3 = VEC3_NAN


class ManualControlSetpoint(NamedTuple):
    """Sticks, normalised: roll/pitch/yaw in [-1, 1], throttle in [0, 1] (MANUAL_CONTROL). Pitch > 0 is
    the stick pushed forward (nose down, fly forward), roll > 0 right, yaw > 0 nose right; NaN = axis
    not present."""

    timestamp_us: int
    timestamp_sample_us: int
    roll: float
    pitch: float
    yaw: float
    throttle: float


class OffboardSetpoint(NamedTuple):
    """What an offboard client streams (SET_POSITION_TARGET_* / SET_ATTITUDE_TARGET)."""

    timestamp_us: int
    timestamp_sample_us: int
    level: OffboardLevel
    position_ned_m: Vec3 = VEC3_NAN
    velocity_ned_m_s: Vec3 = VEC3_NAN
    acceleration_ned_m_s2: Vec3 = VEC3_NAN
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = NAN
    q_wxyz: tuple[float, ...] = (NAN, NAN, NAN, NAN)
    rates_frd_rad_s: Vec3 = VEC3_NAN
    thrust_norm: float = NAN


class MissionItem(NamedTuple):
    """One navigation item in local NED (the mission module converts from global frames)."""

    position_ned_m: Vec3
    acceptance_radius_m: float = NAN  # NaN = the trajectory follower's default
    hold_time_s: float = 0.0
    yaw_rad: float = NAN
    kind: int = 16  # MAV_CMD_NAV_* (16 waypoint, 22 takeoff, 21 land, 20 RTL, 19 loiter time)
    speed_m_s: float = NAN  # NaN = unchanged (DO_CHANGE_SPEED folds into the next item)
    roi_ned_m: Vec3 = VEC3_NAN  # the Region of Interest to face while flying it (DO_SET_ROI_LOCATION)


class Mission(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    items: tuple[MissionItem, ...]
    mission_id: int = 0  # changes on every upload so the navigator restarts
    start_index: int = 0


class FenceShape(NamedTuple):
    """One stored geofence area as uploaded (MISSION_TYPE_FENCE), in global coordinates: the local
    frame's origin can move, so each consumer places it with :mod:`mavfc.frames` when it reads it.
    A polygon has ``vertices_deg`` (lat, lon) and NaN radius; a circle has one vertex, its centre."""

    inclusion: bool  # True: the vehicle must be inside; False: it must stay out
    vertices_deg: tuple[tuple[float, float], ...]
    radius_m: float = NAN


class Geofence(NamedTuple):
    """Every stored fence area (empty = no fence), republished after each accepted upload or clear."""

    timestamp_us: int
    timestamp_sample_us: int
    shapes: tuple[FenceShape, ...]
    fence_id: int = 0  # changes on every change, so consumers re-place it only then


class RallyPoint(NamedTuple):
    """A safe landing point (MISSION_TYPE_RALLY). ``alt_m`` is above home when ``relative_alt``,
    else AMSL (the item's frame)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    relative_alt: bool = True


class RallyPoints(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    points: tuple[RallyPoint, ...]


class MissionProgress(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    mission_id: int
    current_index: int
    reached_index: int  # -1 = none reached yet
    finished: bool


class TrajectorySetpoint(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    position_ned_m: Vec3 = VEC3_NAN
    velocity_ned_m_s: Vec3 = VEC3_NAN  # feed-forward when the position is also set
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = NAN
    acceleration_ned_m_s2: Vec3 = VEC3_NAN  # feed-forward


class VehicleAttitudeSetpoint(NamedTuple):
    """Tilt in Euler ZYX angles: the paper commands roll/pitch + yaw rate. ``yaw_rad`` NaN = yaw-rate
    control only (no heading, IMU-only AHRS)."""

    timestamp_us: int
    timestamp_sample_us: int
    roll_rad: float
    pitch_rad: float
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = 0.0
    thrust_norm: float = NAN


class VehicleRatesSetpoint(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    rates_frd_rad_s: Vec3
    thrust_norm: float = NAN


class VehicleThrustSetpoint(NamedTuple):
    """Base (collective) thrust from the altitude controller, normalised [0, 1] of full thrust."""

    timestamp_us: int
    timestamp_sample_us: int
    thrust_norm: float


class ActuatorControls(NamedTuple):
    """Rate controller -> mixer: torque in [-1, 1] per FRD axis, collective thrust in [0, 1]."""

    timestamp_us: int
    timestamp_sample_us: int
    torque_frd_norm: Vec3
    thrust_norm: float


class ActuatorMotors(NamedTuple):
    """Per-motor normalised thrust command in [0, 1]; motor order in :mod:`mavfc.lib.mixer`."""

    timestamp_us: int
    timestamp_sample_us: int
    control: tuple[float, float, float, float]
    armed: bool


class ControlAllocatorStatus(NamedTuple):
    """What the mixer could not deliver, fed back to the integrators (anti-windup).
    ``saturation_frd`` per axis: +1 = saturated in the positive direction, -1 negative, 0 free."""

    timestamp_us: int
    timestamp_sample_us: int
    saturation_frd: tuple[int, int, int]
    thrust_saturation: int  # +1 top, -1 bottom, 0 free
    unallocated_torque_frd: Vec3 = VEC3_ZERO


class RateCtrlStatus(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    integrator_frd: Vec3


class ParameterUpdate(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    instance: int  # counts changes
    name: str = ""  # last parameter changed ("" = many)


class LoopStatus(NamedTuple):
    """The scheduler's last window, published by the loop itself at each roll (~1 Hz, autopilot time)."""

    timestamp_us: int
    timestamp_sample_us: int
    window_s: float
    load: float  # fraction of the window spent in scheduled runs (their trigger chains included)
    overruns: tuple[tuple[str, int], ...] = ()  # (module, runs longer than its period) this window, if any


class BatteryStatus(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    voltage_v: float
    current_a: float
    remaining_frac: float  # [0, 1]
    discharged_mah: float
    cell_count: int = 4


class HomePosition(NamedTuple):
    """Where the vehicle returns to, and the heading it had there (PX4 ``home_position.yaw``: the
    heading at arming, or DO_SET_HOME's param4); Return lands facing it. NaN yaw = none recorded
    (the heading was unknown): Return then keeps the return leg's heading."""

    timestamp_us: int
    timestamp_sample_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    position_ned_m: Vec3 = VEC3_ZERO
    valid: bool = True
    yaw_rad: float = NAN


class HoverThrustEstimate(NamedTuple):
    """Collective thrust that holds altitude, from its one owner (the position controller's
    ``MPC_THR_HOVER``), for the land detector and the stick mapping (PX4 hover_thrust_estimate)."""

    timestamp_us: int
    timestamp_sample_us: int
    hover_thrust_norm: float
    valid: bool = True


class NavigatorDefaults(NamedTuple):
    """The navigator's own settings others need (mission conversion): takeoff altitude above home
    and cruise speed, from ``MIS_TAKEOFF_ALT`` and ``MPC_XY_CRUISE``, which the navigator owns."""

    timestamp_us: int
    timestamp_sample_us: int
    takeoff_alt_m: float
    cruise_speed_m_s: float


class OrbitStatus(NamedTuple):
    """The orbit being flown (PX4 orbit_status, sent as ORBIT_EXECUTION_STATUS). ``radius_m`` is
    signed as MAV_CMD_DO_ORBIT's: positive = clockwise seen from above."""

    timestamp_us: int
    timestamp_sample_us: int
    radius_m: float
    center_lat_deg: float
    center_lon_deg: float
    center_alt_amsl_m: float
    yaw_behaviour: int
    speed_m_s: float = NAN  # tangential, positive (the direction is the radius' sign)
    center_ned_m: Vec3 = VEC3_NAN


class FollowTarget(NamedTuple):
    """A Follow Me target report (MAVLink FOLLOW_TARGET, validated): where the target is, global.
    ``timestamp_sample_us`` is the arrival time on our clock (the sender's own time is not ours);
    ``velocity_ned_m_s`` is NaN unless the report says it carries one (``est_capabilities`` bit 1);
    ``alt_amsl_m`` NaN: no altitude."""

    timestamp_us: int
    timestamp_sample_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = NAN
    velocity_ned_m_s: Vec3 = VEC3_NAN


class TelemetryStatus(NamedTuple):
    """Ground-station link health, published by the MAVLink module (ages on the wall clock)."""

    timestamp_us: int
    timestamp_sample_us: int
    gcs_seen: bool  # a GCS heartbeat was ever received
    gcs_heartbeat_age_s: float  # inf if never


class StatusText(NamedTuple):
    timestamp_us: int
    timestamp_sample_us: int
    severity: int  # MAV_SEVERITY (0 emergency .. 7 debug)
    text: str


# --------------------------------------------------------------------------- registry

TOPICS: dict[str, type] = {
    "sensor_imu": SensorImu,
    "vehicle_imu_status": VehicleImuStatus,
    "sensor_mag": SensorMag,
    "sensor_baro": SensorBaro,
    "sensor_gps": SensorGps,
    "gps_inject_data": GpsInjectData,
    "distance_sensor": DistanceSensor,
    "vehicle_attitude": VehicleAttitude,
    "vehicle_attitude_groundtruth": VehicleAttitude,
    "vehicle_angular_velocity": VehicleAngularVelocity,
    "vehicle_angular_velocity_groundtruth": VehicleAngularVelocity,
    "vehicle_local_position": VehicleLocalPosition,
    "vehicle_local_position_groundtruth": VehicleLocalPosition,
    "vehicle_visual_odometry": VehicleVisualOdometry,
    "vehicle_wind": VehicleWind,
    "vehicle_land_detected": VehicleLandDetected,
    "vehicle_status": VehicleStatus,
    "vehicle_control_mode": VehicleControlMode,
    "vehicle_command": VehicleCommand,
    "vehicle_command_ack": VehicleCommandAck,
    "vehicle_command_accepted": VehicleCommandAccepted,
    "sensor_health": SensorHealth,
    "sensors_status": SensorsStatus,
    "pilot_setpoint": PilotSetpoint,
    "manual_control_setpoint": ManualControlSetpoint,
    "offboard_setpoint": OffboardSetpoint,
    "mission": Mission,
    "mission_progress": MissionProgress,
    "geofence": Geofence,
    "rally_points": RallyPoints,
    "trajectory_setpoint": TrajectorySetpoint,
    "vehicle_attitude_setpoint": VehicleAttitudeSetpoint,
    "vehicle_rates_setpoint": VehicleRatesSetpoint,
    "vehicle_thrust_setpoint": VehicleThrustSetpoint,
    "actuator_controls": ActuatorControls,
    "actuator_motors": ActuatorMotors,
    "control_allocator_status": ControlAllocatorStatus,
    "rate_ctrl_status": RateCtrlStatus,
    "parameter_update": ParameterUpdate,
    "loop_status": LoopStatus,
    "battery_status": BatteryStatus,
    "home_position": HomePosition,
    "statustext": StatusText,
    "telemetry_status": TelemetryStatus,
    "hover_thrust_estimate": HoverThrustEstimate,
    "navigator_defaults": NavigatorDefaults,
    "orbit_status": OrbitStatus,
    "follow_target": FollowTarget,
}

# Topics whose every message matters (commands, acks, text): the bus keeps a queue for them.
# sensor_imu too: the vibration module reads every sample in batches (64 holds 50 ms at 1 kHz, its
# 25 Hz period with room for jitter), so the inner loop pays one append instead of the metrics.
QUEUED_TOPICS: dict[str, int] = {
    "sensor_imu": 64,
    "vehicle_command": 16,
    "gps_inject_data": 16,  # every fragment, in order (up to four per GPS_RTCM_DATA message)
    "vehicle_command_ack": 16,
    "vehicle_command_accepted": 16,
    "statustext": 16,
}
