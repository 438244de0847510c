"""Failure injection as PX4 SITL offers it (MAV_CMD_INJECT_FAILURE, MAVSDK's Failure plugin).

TRIGGER: none (50 Hz). SUBSCRIBES: vehicle_command_accepted. PUBLISHES: statustext. PARAMS: none
(the commander accepts INJECT_FAILURE only while its ``SYS_FAILURE_EN`` = 1, and checks unit, type
and instance; this module acts on its verdict only).

It sits between the HAL and the drivers' modules: at construction (before them, so it is first in
the stack) it puts a thin proxy in front of each HAL source. With no failure injected a proxy's
``read`` / ``write`` *is* the device's own bound method: the inner loop pays one attribute lookup
(about 20 ns per read, against a 19 us loop). Per unit:

* ``OFF``: no data (``read`` returns None; a motor's output is 0);
* ``STUCK``: the last value before the failure, with fresh timestamps (a frozen chip);
* ``GARBAGE``: seeded random values of the right shape (a corrupted bus);
* ``OK``: back to the device.

The gyro and the accelerometer share one IMU sample: OFF on either silences the IMU (one chip),
STUCK / GARBAGE touch only that sensor's field. The failsafes then react as to a real failure.
"""

from __future__ import annotations

import random
from typing import Any

from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import CommandId, FailureType, FailureUnit

_HAL_SLOT = {FailureUnit.SENSOR_GYRO: "imu", FailureUnit.SENSOR_ACCEL: "imu", FailureUnit.SENSOR_MAG: "mag",
             FailureUnit.SENSOR_BARO: "baro", FailureUnit.SENSOR_GPS: "gps"}
_FIELD = {FailureUnit.SENSOR_GYRO: "gyro_frd_rad_s", FailureUnit.SENSOR_ACCEL: "accel_frd_m_s2"}


class _SourceProxy:
    """A HAL source whose ``read`` is the device's own until a failure is set."""

    def __init__(self, source: Any, rng: random.Random) -> None:
        self.source = source
        self.read = source.read
        self._rng = rng
        self.faults: dict[str | None, FailureType] = {}  # field (None = whole sample) -> failure
        self._stuck: Any = None

    def __getattr__(self, name: str) -> Any:  # the driver's own attributes (counters, config) show through
        return getattr(self.source, name)

    def set(self, field: str | None, kind: FailureType) -> None:
        if kind == FailureType.OK:
            self.faults.pop(field, None)
            self.faults.pop(None, None)  # OK also ends an OFF of the whole chip
        else:
            self.faults[field] = kind
        self._stuck = None
        self.read = self._faulty_read if self.faults else self.source.read  # type: ignore[method-assign]

    def _garbage(self, value: Any) -> Any:
        if isinstance(value, tuple):
            return tuple(self._rng.uniform(-1e3, 1e3) for _ in value)
        if isinstance(value, float):
            return self._rng.uniform(-1e5, 1e5)
        return value

    def _faulty_read(self) -> Any:
        s = self.source.read()
        if s is None:
            return None
        if self._stuck is None:
            self._stuck = s
        out = s
        for field, kind in self.faults.items():
            if kind == FailureType.OFF:
                return None
            names = [field] if field is not None else [f for f in s._fields if f != "timestamp_sample_us"]
            if kind == FailureType.STUCK:
                out = out._replace(**{f: getattr(self._stuck, f) for f in names})
            elif kind == FailureType.GARBAGE:
                out = out._replace(**{f: self._garbage(getattr(out, f)) for f in names})
        return out


class _MotorProxy:
    """The motor output; a failed motor gets 0 whatever the mixer asks."""

    def __init__(self, motors: Any) -> None:
        self.motors = motors
        self.write = motors.write
        self.off: set[int] = set()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.motors, name)

    def set(self, motor: int, kind: FailureType) -> None:
        motors = range(4) if motor < 0 else (motor,)
        for m in motors:
            (self.off.add if kind == FailureType.OFF else self.off.discard)(m)
        self.write = self._faulty_write if self.off else self.motors.write  # type: ignore[method-assign]

    def _faulty_write(self, control: tuple[float, float, float, float], armed: bool) -> None:
        self.motors.write(tuple(0.0 if i in self.off else c for i, c in enumerate(control)), armed)


class FailureInjectorModule(Module):
    NAME = "failure_injector"
    TRIGGER = None
    RATE_HZ = 50.0
    SUBSCRIBES = ("vehicle_command_accepted",)
    PUBLISHES = ("statustext",)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._cmd_sub = self.sub("vehicle_command_accepted")
        rng = random.Random(0)
        self._proxies: dict[str, _SourceProxy] = {}
        for slot in ("imu", "mag", "baro", "gps"):
            src = getattr(self.hal, slot)
            if src is not None:
                self._proxies[slot] = _SourceProxy(src, rng)
                setattr(self.hal, slot, self._proxies[slot])
        self._motors = _MotorProxy(self.hal.motors) if self.hal.motors is not None else None
        if self._motors is not None:
            self.hal.motors = self._motors

    def run(self) -> None:
        for cmd in self._cmd_sub.drain():
            if cmd.command == CommandId.INJECT_FAILURE:
                self._inject(FailureUnit(int(cmd.param1)), FailureType(int(cmd.param2)),
                             int(cmd.param3) if cmd.param3 == cmd.param3 else 0)

    def _inject(self, unit: FailureUnit, kind: FailureType, instance: int) -> None:
        if unit == FailureUnit.SYSTEM_MOTOR:
            target = self._motors
            if target is not None:
                target.set(instance - 1, kind)  # instance 1..4; 0 = all (-1)
        else:
            proxy = self._proxies.get(_HAL_SLOT[unit])
            if proxy is None or instance > 1:
                self.say(4, f"Failure injection: no {unit.name} {instance}")
                return
            field = None if kind == FailureType.OFF else _FIELD.get(unit)  # OFF: the whole chip
            proxy.set(field, kind)
        self.say(4, f"Failure injected: {unit.name} {kind.name}" + (f" #{instance}" if instance else ""))
