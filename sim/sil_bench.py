"""``mavfc bench``: what the inner loop costs and how fast SIL runs.

(a) Inner-loop cost: the IMU module's run, which drives IMU -> AHRS -> attitude -> rate -> mixer
synchronously through the bus, timed one tick at a time (median and p99) while the vehicle hovers
in SIL with sensor feedback. The simulator and the slow modules run between the timed calls but
are not counted.

(b) Real-time factor: simulated seconds per wall second for a hover with the whole stack (all
modules, sensor feedback, physics at 1 kHz), at 250 Hz and 1 kHz control.
"""

from __future__ import annotations

import statistics
import time

from mavfc.msgs import NavState, PilotSetpoint, VehicleCommand

from .sil import Sil, SilConfig


def _hover(sil: Sil) -> None:
    now = sil.clock.now_us()
    sil.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
    cmd = sil.bus.publication("vehicle_command")
    from mavfc.modules.commander import NAV_TO_PX4

    main, sub = NAV_TO_PX4[NavState.POSCTL]
    cmd.publish(VehicleCommand(now, now, 176, 1.0, float(main), float(sub)))
    cmd.publish(VehicleCommand(now, now, 400, 1.0))


def _keep_pilot(sil: Sil) -> None:
    now = sil.clock.now_us()
    sil.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))


def inner_loop(ticks: int, rate_hz: int = 250) -> dict[str, float]:
    sil = Sil(SilConfig(rate_hz=rate_hz, feedback="sensors"))
    sil.step()
    _hover(sil)
    for _ in range(20):
        sil.run_for(0.25)
        _keep_pilot(sil)
    imu = next(s for s in sil.ap._scheduled if s.module.NAME == "imu")
    inner = imu.run
    samples: list[int] = []
    pc = time.perf_counter_ns

    def timed() -> None:
        t0 = pc()
        inner()
        samples.append(pc() - t0)

    imu.run = timed
    n = 0
    while len(samples) < ticks:
        sil.step()
        n += 1
        if n % 50 == 0:
            _keep_pilot(sil)
    imu.run = inner
    us = sorted(s / 1000.0 for s in samples)
    return {"ticks": len(us), "median_us": statistics.median(us), "p99_us": us[int(0.99 * (len(us) - 1))],
            "rate_hz": rate_hz}


def rtf(seconds: float, rate_hz: int, physics_hz: int = 1000) -> dict[str, float]:
    sil = Sil(SilConfig(rate_hz=rate_hz, physics_hz=physics_hz, feedback="sensors"))
    sil.step()
    _hover(sil)
    t0 = time.perf_counter()
    left = seconds
    while left > 0:
        chunk = min(0.5, left)
        sil.run_for(chunk)
        _keep_pilot(sil)
        left -= chunk
    wall = time.perf_counter() - t0
    return {"rate_hz": rate_hz, "physics_hz": physics_hz, "sim_s": seconds, "wall_s": wall,
            "rtf": seconds / wall}


def run_bench(seconds: float = 60.0, ticks: int = 5000) -> dict[str, object]:
    return {"inner_loop": inner_loop(ticks), "rtf": [rtf(seconds, 250), rtf(seconds, 1000)]}
