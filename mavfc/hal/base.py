"""The HAL interface. Real drivers (MPU-6050 over I2C, PWM, serial) and the simulator implement
these Protocols, so the same modules fly in SIL, HIL and on the Pi unchanged.

Every source is *polled* by its module: ``read()`` returns the newest sample not yet returned, or
``None``. Samples carry the time they were taken, on the autopilot's injected clock.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

from mavfc.msgs import DeviceHealth

Vec3 = tuple[float, float, float]


class ImuSample(NamedTuple):
    timestamp_sample_us: int
    gyro_frd_rad_s: Vec3
    accel_frd_m_s2: Vec3  # specific force
    temperature_c: float = float("nan")


class MagSample(NamedTuple):
    timestamp_sample_us: int
    field_frd_gauss: Vec3


class BaroSample(NamedTuple):
    timestamp_sample_us: int
    pressure_pa: float
    temperature_c: float


class GpsSample(NamedTuple):
    timestamp_sample_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: Vec3
    fix_type: int
    satellites: int
    eph_m: float  # 1-sigma horizontal position accuracy (UBX hAcc)
    epv_m: float  # 1-sigma vertical position accuracy (UBX vAcc)
    # What a receiver reports beyond the fix (NaN = not reported, e.g. HIL_GPS or NMEA speed accuracy):
    alt_ellipsoid_m: float = float("nan")  # height above the WGS-84 ellipsoid (UBX height)
    speed_acc_m_s: float = float("nan")  # 1-sigma speed accuracy (UBX sAcc)
    heading_acc_rad: float = float("nan")  # 1-sigma course-over-ground accuracy (UBX headAcc)
    hdop: float = float("nan")  # dilution of precision, dimensionless
    vdop: float = float("nan")


class RangeSample(NamedTuple):
    """A downward rangefinder's reading and the limits the device itself reports."""

    timestamp_sample_us: int
    distance_m: float  # along the sensor axis
    min_distance_m: float
    max_distance_m: float
    signal_quality: int = -1  # PX4's: -1 unknown, 0 invalid, 1..100
    variance_m2: float = float("nan")  # NaN: not reported


class TruthState(NamedTuple):
    """Ground truth (simulator) or an external motion-capture fix (hardware)."""

    timestamp_sample_us: int
    position_ned_m: Vec3
    velocity_ned_m_s: Vec3
    acceleration_ned_m_s2: Vec3
    q_wxyz: tuple[float, float, float, float]
    rates_frd_rad_s: Vec3
    # Geodetic origin of the NED frame (the simulator's home / the mocap frame's survey point).
    ref_lat_deg: float = float("nan")
    ref_lon_deg: float = float("nan")
    ref_alt_amsl_m: float = float("nan")


class BatterySample(NamedTuple):
    timestamp_sample_us: int
    voltage_v: float
    current_a: float
    discharged_mah: float


@runtime_checkable
class ImuSource(Protocol):
    def read(self) -> ImuSample | None: ...


@runtime_checkable
class MagSource(Protocol):
    def read(self) -> MagSample | None: ...


@runtime_checkable
class BaroSource(Protocol):
    def read(self) -> BaroSample | None: ...


@runtime_checkable
class GpsSource(Protocol):
    def read(self) -> GpsSample | None: ...


@runtime_checkable
class RangeSource(Protocol):
    def read(self) -> RangeSample | None: ...


@runtime_checkable
class TruthSource(Protocol):
    def read(self) -> TruthState | None: ...


@runtime_checkable
class BatterySource(Protocol):
    def read(self) -> BatterySample | None: ...


@runtime_checkable
class MotorOutput(Protocol):
    def write(self, control: tuple[float, float, float, float], armed: bool) -> None:
        """Per-motor normalised thrust in [0, 1] (motor order of :mod:`mavfc.lib.mixer`)."""
        ...


@dataclass
class Hal:
    """What one platform offers. Absent devices are ``None``; modules that need them stand aside."""

    imu: ImuSource | None = None
    mag: MagSource | None = None
    baro: BaroSource | None = None
    gps: GpsSource | None = None
    rangefinder: RangeSource | None = None  # downward distance sensor (optional on every platform)
    truth: TruthSource | None = None
    battery: BatterySource | None = None
    motors: MotorOutput | None = None
    # Every device's health (drivers count bus errors, declare a stuck or failed sensor); the
    # app's health monitor publishes it as ``sensor_health`` for pre-arm checks and SYS_STATUS.
    health: Callable[[], tuple[DeviceHealth, ...]] | None = None
    # Where RTK/DGPS corrections (RTCM bytes) for the GPS receiver go; returns the bytes it took.
    # None where the GPS takes none (HIL's HIL_GPS): the corrections are then dropped.
    gps_inject: Callable[[bytes], int] | None = None
    # A simulator's ground truth now (SIL, HIL): logged and offered as HIL_STATE_QUATERNION on
    # request, never fed to control. None on a vehicle; a motion-capture rig belongs on ``truth``.
    groundtruth: Callable[[], TruthState | None] | None = None
    # Put every output in its safe state (motors to the disarmed pulse) and release the buses.
    # The app calls it on exit, on SIGINT/SIGTERM and after an unhandled error.
    shutdown: Callable[[], None] | None = None
