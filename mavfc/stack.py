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
from mavfc.modules.flight_mode_manager import FlightModeManagerModule
from mavfc.modules.health import HealthModule
from mavfc.modules.imu import ImuModule
from mavfc.modules.land_detector import LandDetectorModule
from mavfc.modules.mixer import MixerModule
from mavfc.modules.navigator import NavigatorModule
from mavfc.modules.pos_control import PosControlModule
from mavfc.modules.position_estimator import PositionEstimatorModule
from mavfc.modules.pwm_out import PwmOutModule
from mavfc.modules.rate_control import RateControlModule
from mavfc.modules.sensors import SensorsModule
from mavfc.modules.truth_estimator import TruthEstimatorModule

FEEDBACKS = ("truth", "sensors", "estimator")


def flight_modules(feedback: str = "sensors") -> list[type[Module]]:
    """``truth``: attitude, rates and position from the truth source (the paper's SIL setup).
    ``sensors``: the IMU -> AHRS chain supplies attitude and rates; position from the truth source
    (the issue's definition of the experiments' sensor feedback).
    ``estimator``: no truth in the loop: the AHRS and the position estimator (IMU + GPS + baro), as
    on the vehicle."""
    if feedback not in FEEDBACKS:
        raise ValueError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
    # health before the commander: its pre-arm checks see this tick's device health
    mods: list[type[Module]] = [HealthModule, CommanderModule, LandDetectorModule, SensorsModule,
                                TruthEstimatorModule]
    if feedback in ("sensors", "estimator"):
        mods += [ImuModule, AhrsModule]
    if feedback == "estimator":
        mods += [PositionEstimatorModule]  # after the AHRS: same sensor_imu pass, this sample's attitude
    mods += [FlightModeManagerModule, NavigatorModule, PosControlModule, AttControlModule, RateControlModule,
             MixerModule, PwmOutModule]  # the output last: it writes this tick's actuator_motors
    # 50 Hz, idle until the commander accepts a PREFLIGHT_CALIBRATION. It acts only on the commander's
    # verdicts (vehicle_command_accepted), so it joins once the commander publishes them.
    if feedback in ("sensors", "estimator") and "vehicle_command_accepted" in CommanderModule.PUBLISHES:
        mods += [CalibrationModule]
    return mods


def feedback_overrides(feedback: str) -> dict[str, float]:
    return {"EST_TRUTH_ATT": 1 if feedback == "truth" else 0, "EST_TRUTH_POS": 0 if feedback == "estimator" else 1}
