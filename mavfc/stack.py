"""The standard module set, in run order. One list for SIL, HIL and the Pi.

Scheduled modules run in list order within a tick (health monitor and commander first, so device
health and the mode flags are fresh; then the estimators, whose publications trigger the control
chain). Triggered modules run in list order on their topic: the setpoint producers on
``vehicle_local_position`` (flight-mode manager, navigator) come before the position controller
that consumes their output.
"""

from __future__ import annotations

import mavfc.profiles  # noqa: F401  (registers the named gain profiles)
from mavfc.modules.ahrs import AhrsModule
from mavfc.modules.att_control import AttControlModule
from mavfc.modules.base import Module
from mavfc.modules.calibration import CalibrationModule
from mavfc.modules.commander import CommanderModule
from mavfc.modules.ekf import EkfModule
from mavfc.modules.failure_injector import FailureInjectorModule
from mavfc.modules.flight_mode_manager import FlightModeManagerModule
from mavfc.modules.health import HealthModule
from mavfc.modules.imu import ImuModule
from mavfc.modules.land_detector import LandDetectorModule
from mavfc.modules.loop_monitor import LoopMonitorModule
from mavfc.modules.mixer import MixerModule
from mavfc.modules.navigator import NavigatorModule
from mavfc.modules.pos_control import PosControlModule
from mavfc.modules.position_estimator import PositionEstimatorModule
from mavfc.modules.pwm_out import PwmOutModule
from mavfc.modules.rate_control import RateControlModule
from mavfc.modules.sensor_monitor import SensorMonitorModule
from mavfc.modules.sensors import SensorsModule
from mavfc.modules.truth_estimator import TruthEstimatorModule
from mavfc.modules.vibration import VibrationModule
from mavfc.modules.wind_estimator import WindEstimatorModule

FEEDBACKS = ("truth", "sensors", "estimator", "madgwick", "eskf")
# The no-truth estimation strategies: "madgwick" = AHRS (Madgwick) + position Kalman filter, "eskf" =
# one error-state Kalman filter for attitude, velocity, position and biases. "estimator" is the default one.
NO_TRUTH = ("estimator", "madgwick", "eskf")
ESTIMATOR = "eskf"  # measured better than "madgwick" on every metric (README, "Accuracy": 20 seeds)


def flight_modules(feedback: str = "sensors") -> list[type[Module]]:
    """``truth``: attitude, rates and position from the truth source (the paper's SIL setup).
    ``sensors``: the IMU -> AHRS chain supplies attitude and rates; position from the truth source
    (the issue's definition of the experiments' sensor feedback).
    ``estimator``: no truth in the loop, as on the vehicle, with the default strategy ``ESTIMATOR``:
    ``madgwick`` (the AHRS and the position estimator, IMU + GPS + baro) or ``eskf`` (one
    error-state Kalman filter, :mod:`mavfc.modules.ekf`)."""
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
    # The failure injector first: it puts its (free until used) proxies in front of the HAL sources
    # before the driver modules take them. Health and the sensor monitor before the commander: its
    # pre-arm checks and sensor failsafes see this tick's verdicts.
    mods: list[type[Module]] = [FailureInjectorModule, HealthModule, SensorMonitorModule, LoopMonitorModule,
                                CommanderModule, LandDetectorModule, SensorsModule, TruthEstimatorModule]
    est = ESTIMATOR if feedback == "estimator" else feedback
    if est == "eskf":
        mods += [ImuModule, EkfModule]
    elif feedback in ("sensors", *NO_TRUTH):
        mods += [ImuModule, AhrsModule]
    if est == "madgwick":
        mods += [PositionEstimatorModule]  # after the AHRS: same sensor_imu pass, this sample's attitude
    mods += [FlightModeManagerModule, NavigatorModule, PosControlModule, AttControlModule, RateControlModule,
             MixerModule, PwmOutModule]  # the output last: it writes this tick's actuator_motors
    # the wind from the rotors' drag (on vehicle_local_position, after the control chain: nothing in it
    # waits for the wind), whichever source the position comes from
    mods += [WindEstimatorModule]
    # 50 Hz, idle until the commander accepts a PREFLIGHT_CALIBRATION (it acts only on the commander's
    # verdicts on vehicle_command_accepted); and the IMU's vibration metrics (25 Hz, every sample in a
    # batch): wherever real sensors feed the loop.
    if feedback in ("sensors", *NO_TRUTH):
        mods += [CalibrationModule, VibrationModule]
    return mods


def feedback_overrides(feedback: str) -> dict[str, float]:
    return {"EST_TRUTH_ATT": 1 if feedback == "truth" else 0, "EST_TRUTH_POS": 0 if feedback in NO_TRUTH else 1}
