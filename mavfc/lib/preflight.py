"""Pre-arm verdicts on the HAL's device health, worded as PX4's preflight checks word them.

PX4 names the failing sensor and its instance ("Preflight Fail: Accel Sensor 0 missing",
"Preflight Fail: no valid data from Baro 0", "Preflight Fail: Compass #0 fault"), so a pilot
knows which part to look at; QGroundControl shows these texts as the reason arming is refused.
A device the configuration disables is not required. Pure: no bus, no clock.
"""

from __future__ import annotations

from collections.abc import Iterable

from mavfc.msgs import DeviceHealth

# DeviceHealth.name without its instance number -> PX4's word for it. The IMU is reported as its
# accelerometer, which PX4 checks first; a separate gyro or accel device keeps its own word.
_LABELS = {"imu": "Accel", "accel": "Accel", "gyro": "Gyro", "mag": "Compass", "baro": "Baro", "gps": "GPS",
           "motors": "Motor"}


def split_name(name: str) -> tuple[str, int]:
    """("imu", 0) from "imu", ("imu", 1) from "imu1"."""
    stem = name.rstrip("0123456789")
    digits = name[len(stem):]
    return stem, int(digits) if digits else 0


def device_failure(d: DeviceHealth) -> str:
    """Empty when the device is fine (or not required), else PX4's preflight text for it."""
    if not d.enabled:
        return ""
    kind, instance = split_name(d.name)
    label = _LABELS.get(kind, kind.capitalize())
    if not d.present:
        return f"Preflight Fail: {label} Sensor {instance} missing"
    if d.healthy:
        return ""
    text = f"Preflight Fail: Compass #{instance} fault" if kind == "mag" else \
        f"Preflight Fail: no valid data from {label} {instance}"
    return f"{text} ({d.reason})" if d.reason else text


def preflight_failure(devices: Iterable[DeviceHealth]) -> str:
    """The first failing device's text, in the HAL's order (IMU first, as the HAL lists it)."""
    for d in devices:
        why = device_failure(d)
        if why:
            return why
    return ""
