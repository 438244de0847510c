"""The flight state the telemetry tests publish: one value of every topic the stream encoders read,
so every stream has something to send (beside the harness, mavlink_harness.py)."""

from __future__ import annotations

import math

from mavlink_harness import Vehicle

from mavfc import frames
from mavfc.msgs import (
    ActuatorMotors,
    BatteryStatus,
    HomePosition,
    NavState,
    SensorBaro,
    SensorGps,
    SensorImu,
    SensorMag,
    TrajectorySetpoint,
    VehicleAngularVelocity,
    VehicleAttitude,
    VehicleAttitudeSetpoint,
    VehicleLandDetected,
    VehicleLocalPosition,
)

REF = (47.397742, 8.545594, 488.0)


def publish_flight_state(v: Vehicle, yaw: float = 0.5, armed: bool = True) -> None:
    """One value of every topic the encoders read (flying in POSCTL near REF), so every stream has
    something to send."""
    t = v.now()
    v.status(armed, NavState.POSCTL)
    v.publish("sensor_imu", SensorImu(t, t, (0.01, 0.02, 0.03), (0.1, 0.2, -9.8), 40.0))
    v.publish("sensor_mag", SensorMag(t, t, (0.2, 0.0, 0.4)))
    v.publish("sensor_baro", SensorBaro(t, t, 95000.0, 25.0, 498.5))
    v.publish("sensor_gps", SensorGps(t, t, REF[0], REF[1], 498.0, (1.0, 1.0, 0.0), 3, 10, 0.9, 1.5,
                                      545.4, 0.035, math.radians(1.5), 0.7, 1.1))
    v.publish("vehicle_attitude", VehicleAttitude(t, t, frames.q_from_euler(0.1, -0.05, yaw)))
    v.publish("vehicle_angular_velocity", VehicleAngularVelocity(t, t, (0.1, 0.2, 0.3)))
    v.publish("vehicle_local_position", VehicleLocalPosition(
        t, t, (100.0, 50.0, -10.0), (1.0, 2.0, -0.5), heading_rad=yaw, ref_lat_deg=REF[0], ref_lon_deg=REF[1],
        ref_alt_amsl_m=REF[2]))
    v.publish("home_position", HomePosition(t, t, *REF))
    v.publish("battery_status", BatteryStatus(t, t, 15.6, 12.3, 0.55, 800.0))
    v.publish("vehicle_land_detected", VehicleLandDetected(t, t, False))
    v.publish("actuator_motors", ActuatorMotors(t, t, (0.5, 0.6, 0.7, 0.8), armed))
    v.publish("vehicle_attitude_setpoint", VehicleAttitudeSetpoint(t, t, 0.1, 0.0, 0.5, 0.0, 0.6))
    v.publish("trajectory_setpoint", TrajectorySetpoint(t, t, (100.0, 50.0, -10.0), yaw_rad=0.5))
