"""What the Pi driver path costs per IMU sample, so the 1 kHz budget on a Pi is known.

:func:`driver_bench` returns a dict with, for data-ready polling and for the FIFO:

* ``transactions_per_sample`` and ``bytes_per_sample``: counted on the emulated bus while the
  driver runs at the loop rate against the chip at 1 kHz (exact: the driver issues the same
  transfers on a real bus);
* ``wire_us_per_sample_400khz``: the I2C wire time those transfers take at 400 kHz (9 bit times per
  byte plus address/register/restart overhead per transfer), an estimate from the counts;
* ``python_us_per_sample`` (median call time x calls / samples): the driver's own Python time
  (accessor, error accounting, big-endian decoding, SI conversion), timed against a bus that replays recorded replies at
  minimal cost, so neither the emulator nor a kernel is counted. On a Pi, add smbus2's ioctl
  call and the wire time.

and ``inner_loop_*``: one control tick of the flight stack flying a hover through the drivers and
the emulated chips (IMU driver read + IMU -> AHRS -> attitude -> rate -> mixer, then ``pwm_out``
writing the PCA9685), with the time spent inside the emulated buses and chips subtracted
(median / p99; on a Pi add the bus transfers above), plus the real-time factor of that emulated
hover (emulators included).

Run: ``python -m sim.driver_bench`` (the integrator wires it into ``mavfc bench``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

from mavfc.clock import LockstepClock
from mavfc.drivers.mpu6050 import Mpu6050
from mavfc.hal.config import HardwareConfig, ImuConfig
from mavfc.hal.pi import build_pi_hal
from mavfc.loop import Autopilot
from mavfc.msgs import CommandId, NavState, PilotSetpoint, VehicleCommand
from mavfc.stack import feedback_overrides, flight_modules

from .chips.emulation import make_emulation

I2C_HZ = 400_000


def _wire_us(transactions: float, nbytes: float) -> float:
    """Bytes on the wire (9 bit times each) plus 3 bytes per transfer for the address, register
    and repeated-start address (an estimate: start/stop conditions and clock stretching ignored)."""
    return (nbytes + 3.0 * transactions) * 9.0 / I2C_HZ * 1e6


class _ReplayBus:
    """Replays the replies recorded from the emulated bus, in order, with no emulation cost."""

    def __init__(self, replies: list[Any]) -> None:
        self._replies = replies
        self._i = 0

    def _next(self) -> Any:
        r = self._replies[self._i % len(self._replies)]
        self._i += 1
        return r

    def read_byte_data(self, addr: int, reg: int) -> int:
        return self._next()

    def read_i2c_block_data(self, addr: int, reg: int, n: int) -> list[int]:
        return self._next()

    def i2c_rdwr(self, *msgs: Any) -> None:
        data = bytes(self._next())
        ctypes.memmove(msgs[-1].buf, data, len(data))  # as the kernel fills it: no Python per byte

    def write_byte_data(self, addr: int, reg: int, value: int) -> None:
        pass


def _record(bus: Any, replies: list[Any]) -> None:
    """Wrap an emulated bus so every reply the driver gets is recorded for the replay."""
    for name in ("read_byte_data", "read_i2c_block_data"):
        fn = getattr(bus, name)

        def rec(*a: Any, _fn: Callable[..., Any] = fn) -> Any:
            out = _fn(*a)
            replies.append(out)
            return out

        setattr(bus, name, rec)
    rdwr = bus.i2c_rdwr

    def rec_rdwr(*msgs: Any) -> None:
        rdwr(*msgs)
        replies.append(bytes(msgs[-1]))

    bus.i2c_rdwr = rec_rdwr


def imu_path(use_fifo: bool, ticks: int = 2000, rate_hz: int = 250) -> dict[str, float]:
    hw = HardwareConfig(imu=dataclasses.replace(ImuConfig(), use_fifo=use_fifo))
    emu = make_emulation(hw, rate_hz=rate_hz)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    bus = emu.open_i2c(hw.imu.bus)
    imu = hal.imu
    read: Callable[[], Any] = imu.read_all if use_fifo else lambda: [s] if (s := imu.read()) else []
    period = 1_000_000 // rate_hz
    replies: list[Any] = []
    _record(bus, replies)
    t0, b0, n = bus.transactions, bus.bytes_moved, 0
    for _ in range(ticks):
        emu.step_to(emu.clock.now_us() + period)
        n += len(read())
    tr, nb = (bus.transactions - t0) / n, (bus.bytes_moved - b0) / n
    # the driver alone, on recorded replies: the same decode work, no emulator
    clock = LockstepClock()
    drv = Mpu6050.__new__(Mpu6050)
    drv.__dict__.update(imu.__dict__)
    drv.clock = clock
    drv.dev.bus = _ReplayBus(replies)  # the same accessor (error accounting included), replayed
    drv._next_recover_us = 1 << 62
    rd: Callable[[], Any] = drv.read_all if use_fifo else drv.read
    pc = time.perf_counter_ns
    times, got = [], 0
    for _ in range(ticks):
        clock.advance_us(period)
        t = pc()
        out = rd()
        times.append(pc() - t)
        got += len(out) if use_fifo else (out is not None)
    per_call = sorted(x / 1000.0 for x in times)
    return {"samples": n, "transactions_per_sample": tr, "bytes_per_sample": nb,
            "wire_us_per_sample_400khz": _wire_us(tr, nb),
            "python_us_per_sample": statistics.median(per_call) * len(per_call) / max(1, got),
            "python_us_per_call_median": statistics.median(per_call), "loop_rate_hz": rate_hz,
            "chip_rate_hz": hw.imu.sample_rate_hz}


class _BusTimer:
    """Accumulates the time spent inside the emulated buses (and their chips), to subtract it:
    on a Pi that time is smbus2's ioctl and the wire instead, which the emulator cannot stand for."""

    METHODS = ("read_byte_data", "write_byte_data", "read_i2c_block_data", "write_i2c_block_data", "i2c_rdwr")

    def __init__(self, buses: Any) -> None:
        self.ns = 0
        for bus in buses:
            for name in self.METHODS:
                fn = getattr(bus, name)

                def timed(*a: Any, _fn: Callable[..., Any] = fn) -> Any:
                    t = time.perf_counter_ns()
                    try:
                        return _fn(*a)
                    finally:
                        self.ns += time.perf_counter_ns() - t

                setattr(bus, name, timed)


def inner_loop(seconds: float = 10.0, rate_hz: int = 250, use_fifo: bool = False) -> dict[str, float]:
    hw = HardwareConfig(imu=dataclasses.replace(ImuConfig(), use_fifo=use_fifo))
    emu = make_emulation(hw, rate_hz=rate_hz)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    hal.truth = emu.truth_source
    ap = Autopilot(hal, emu.clock, flight_modules("sensors"),
                   param_overrides={"IMU_RATE_HZ": rate_hz, **feedback_overrides("sensors")})
    period = 1_000_000 // rate_hz
    chips = _BusTimer(emu._buses.values())
    sched = {s.module.NAME: s for s in ap._scheduled}
    imu_s, out_s = sched["imu"], sched["pwm_out"]
    samples: list[float] = []
    parts: dict[bool, list[float]] = {True: [], False: []}
    pending = [0]
    pc = time.perf_counter_ns

    def wrap(s: Any, first: bool) -> None:
        inner = s.run

        def timed() -> None:
            c0, t0 = chips.ns, pc()
            inner()
            dt = pc() - t0 - (chips.ns - c0)
            parts[first].append(dt / 1000.0)
            if first:
                pending[0] = dt
            else:
                samples.append((pending[0] + dt) / 1000.0)

        s.run = timed

    def pilot() -> None:
        now = emu.clock.now_us()
        ap.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))

    emu.step_to(period)
    ap.tick()
    pilot()
    now = emu.clock.now_us()
    cmd = ap.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    ap.bus.publication("vehicle_command").publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    for _ in range(3 * rate_hz):  # take off and settle, untimed
        emu.step_to(emu.clock.now_us() + period)
        ap.tick()
    wrap(imu_s, True)
    wrap(out_s, False)
    n = int(seconds * rate_hz)
    w0 = time.perf_counter()
    for k in range(n):
        emu.step_to(emu.clock.now_us() + period)
        ap.tick()
        if k % 50 == 0:
            pilot()
    wall = time.perf_counter() - w0
    us = sorted(samples)
    return {"ticks": len(us), "median_us": statistics.median(us), "p99_us": us[int(0.99 * (len(us) - 1))],
            "imu_run_median_us": statistics.median(parts[True]),
            "pwm_out_run_median_us": statistics.median(parts[False]),
            "rate_hz": rate_hz, "use_fifo": use_fifo, "altitude_m": -emu.truth().position_ned_m[2],
            "real_time_factor_emulated": seconds / wall}


def driver_bench(ticks: int = 2000, seconds: float = 10.0) -> dict[str, Any]:
    return {"imu_polling": imu_path(False, ticks), "imu_fifo": imu_path(True, ticks),
            "inner_loop_polling": inner_loop(seconds, 250, False),
            "inner_loop_fifo": inner_loop(seconds, 250, True)}


if __name__ == "__main__":
    print(json.dumps(driver_bench(), indent=2))
