"""What the error-state Kalman filter costs per control tick, on the calls a real SIL flight makes.

Why a trace replay: in SIL the filter's cost is mixed with the simulator's and the other modules',
and on a shared machine one SIL run against another is mostly noise. So the filter's calls
(``align``, ``predict``, ``fuse_*`` with their arguments) are recorded once from a seeded SIL
flight (``estimator`` feedback: the filter closes the loop; hover, then position steps), and
replayed back-to-back into a fresh :class:`~mavfc.lib.eskf.Eskf` with the same configuration.
The replay is deterministic: it ends in the recorded flight's final state (checked, so a figure
never comes from a filter that took another path). Reported: CPU time (``thread_time``, less
disturbed by other processes than wall time) per IMU sample, the median over ``repeats`` rounds
with the range, and a per-method split (wall clock per call, summed).

``python -m sim.eskf_bench`` prints it; :func:`eskf_bench` returns the figures for ``mavfc bench``.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import time
from typing import Any

from mavfc.lib.eskf import Eskf, EskfConfig
from mavfc.msgs import CommandId, NavState, PilotSetpoint, VehicleCommand

from .sil import Sil, SilConfig

_METHODS = ("align", "predict", "fuse_gps", "fuse_baro", "fuse_mag_heading", "fuse_zero_velocity",
            "fuse_range", "fuse_vision", "configure")
Trace = list[tuple[str, tuple[Any, ...], dict[str, Any]]]


class _Recording:
    """The module's filter, seen through a recorder: the calls in :data:`_METHODS` are appended
    to the trace and passed on; every other attribute is the filter's own, read and written."""

    def __init__(self, est: Eskf, trace: Trace) -> None:
        object.__setattr__(self, "_est", est)
        object.__setattr__(self, "_trace", trace)

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._est, name)
        if name not in _METHODS:
            return attr
        trace = self._trace

        def call(*a: Any, **k: Any) -> Any:
            trace.append((name, a, k))
            return attr(*a, **k)

        return call

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._est, name, value)


def record(seconds: float = 20.0, rate_hz: int = 250, seed: int = 3) -> tuple[EskfConfig, Trace, tuple]:
    """The filter's calls in a SIL flight: 0.5 s on the ground, then hover at 2 m with a 1.8 m
    position step every 4 s. Returns the configuration, the calls and the final state."""
    sil = Sil(SilConfig(rate_hz=rate_hz, physics_hz=1000, feedback="estimator", seed=seed))
    ekf = next(m for m in sil.ap.modules if m.NAME == "ekf")
    est = ekf.est
    cfg = dataclasses.replace(est.cfg)
    trace: Trace = []
    ekf.est = _Recording(est, trace)  # (the compiled filter's methods cannot be replaced on it)
    sil.run_for(0.5)
    now = sil.clock.now_us()
    sp = sil.bus.publication("pilot_setpoint")
    sp.publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
    cmd = sil.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    for k in range(int(seconds * rate_hz)):
        sil.step()
        if k % 50 == 0:
            now = sil.clock.now_us()
            pos = (0.0, 0.0, -2.0) if (k // (4 * rate_hz)) % 2 == 0 else (1.5, -1.0, -2.5)
            sp.publish(PilotSetpoint(now, now, position_ned_m=pos))
    ekf.est = est
    return cfg, trace, (est.position, est.velocity, est.q)


def _replay(cfg: EskfConfig, trace: Trace, split: bool) -> tuple[float, dict[str, int], Eskf]:
    f = Eskf(dataclasses.replace(cfg))
    calls = [(getattr(f, n), a, k, n) for n, a, k in trace]
    by: dict[str, int] = {}
    if split:
        pc = time.perf_counter_ns
        for fn, a, k, n in calls:
            t0 = pc()
            fn(*a, **k)
            by[n] = by.get(n, 0) + pc() - t0
        return 0.0, by, f
    tt = time.thread_time_ns
    t0 = tt()
    for fn, a, k, _ in calls:
        fn(*a, **k)
    return (tt() - t0) * 1e-3, by, f


def eskf_bench(seconds: float = 20.0, rate_hz: int = 250, repeats: int = 5) -> dict[str, object]:
    """Microseconds of filter work per IMU sample (= per control tick when the IMU runs at the
    control rate), on a recorded SIL flight."""
    load_start = os.getloadavg()
    cfg, trace, final = record(seconds, rate_hz)
    ticks = sum(1 for n, _, _ in trace if n == "predict")
    totals, splits = [], []
    for _ in range(max(1, int(repeats))):
        us, _, f = _replay(cfg, trace, split=False)
        if (f.position, f.velocity, f.q) != final:
            raise RuntimeError("eskf replay left the recorded flight's path: the figures would be meaningless")
        totals.append(us / ticks)
        splits.append(_replay(cfg, trace, split=True)[1])
    names = sorted({n for s in splits for n in s}, key=lambda n: -statistics.median(s.get(n, 0) for s in splits))
    return {
        "rate_hz": rate_hz, "sim_s": seconds, "ticks": ticks, "calls": len(trace),
        "us_per_tick": statistics.median(totals), "us_per_tick_range": [min(totals), max(totals)],
        "us_per_tick_rounds": totals, "repeats": len(totals),
        "by_method_us_per_tick": {n: statistics.median(s.get(n, 0) for s in splits) * 1e-3 / ticks for n in names},
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
    }


def main() -> None:
    r = eskf_bench()
    lo, hi = r["us_per_tick_range"]  # type: ignore[misc]
    la = r["load_average"]
    print(f"ESKF on a recorded {r['sim_s']:g} s SIL flight at {r['rate_hz']} Hz ({r['ticks']} IMU samples, "
          f"{r['calls']} filter calls), load average {la['start'][0]:.2f} -> {la['end'][0]:.2f}:")  # type: ignore[index]
    print(f"  CPU {r['us_per_tick']:.1f} us per IMU sample (range {lo:.1f}-{hi:.1f} over {r['repeats']} rounds)")
    for n, us in r["by_method_us_per_tick"].items():  # type: ignore[union-attr]
        print(f"  {n:20s} {us:6.2f} us per sample")


if __name__ == "__main__":
    main()
