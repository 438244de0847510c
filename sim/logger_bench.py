"""What the logger costs the control loop (for ``mavfc bench``).

Two figures, at 250 Hz control while the vehicle hovers in SIL with sensor feedback:

* ``fast_path``: the logger module's own ``run()`` on the control thread (queue the due topics'
  records with their emitters), timed each time it runs; ``per_tick_us`` spreads it over every
  inner-loop tick (the module runs at the fastest logged rate, so at ``SDLOG_FAST_HZ`` 50 it runs
  on 1 tick out of 5). Compared with the inner loop (IMU -> AHRS -> attitude -> rate -> mixer)
  timed the same way in the same run, and with the 4 ms control period. ``writer_pack_per_tick_us``
  is the packing the writer thread does for it, off the control path but under the same GIL.
* ``whole``: wall time of a hover with and without the logger, per tick. This also counts the
  writer thread's share of the GIL (packing, joining and writing), which ``fast_path`` cannot see.

For the default SIL profile (PX4 topics + ground truth), the same without ground truth (what a
vehicle logs) and the high-rate profile (every fast topic at the loop rate).
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from mavfc.log.topics import PROFILE_DEFAULT, PROFILE_GROUNDTRUTH, PROFILE_HIGH_RATE
from mavfc.modules.logger import LoggerConfig, LoggerModule

from .sil import Sil, SilConfig
from .sil_bench import _hover, _keep_pilot


def _sil(rate_hz: int, log_dir: Path | None, params: dict[str, float], lossless: bool = False) -> Sil:
    """``lossless`` = the logger as ``mavfc sil`` runs it (lockstep: waits for the disk, and the
    control thread packs); else as on a real-time vehicle (drops when full, the writer packs)."""
    extra: list[Any] = []
    cfg = None
    if log_dir is not None:
        cfg = LoggerConfig(log_dir=log_dir, lossless=lossless)
        extra.append(LoggerModule.configure(cfg))
    sil = Sil(SilConfig(rate_hz=rate_hz, feedback="sensors", params=params), extra_modules=extra)
    if cfg is not None:
        cfg.groundtruth = sil.sim.truth
    sil.step()
    _hover(sil)
    for _ in range(8):
        sil.run_for(0.25)
        _keep_pilot(sil)
    return sil


def _timed(sil: Sil, name: str, out: list[int]) -> Any:
    s = next(s for s in sil.ap._scheduled if s.module.NAME == name)
    inner = s.run
    pc = time.perf_counter_ns

    def timed() -> None:
        t0 = pc()
        inner()
        out.append(pc() - t0)

    s.run = timed
    return s, inner


def _stats(ns: list[int]) -> dict[str, float]:
    us = sorted(x / 1000.0 for x in ns)
    return {"runs": len(us), "median_us": statistics.median(us), "p99_us": us[int(0.99 * (len(us) - 1))],
            "max_us": us[-1]}


def fast_path(ticks: int = 5000, rate_hz: int = 250, high_rate: bool = False,
              groundtruth: bool = True, lossless: bool = False) -> dict[str, Any]:
    """``groundtruth=False`` is the vehicle's case (no simulator truth to log); ``lossless`` the
    lockstep simulation's (the control thread packs)."""
    profile = (PROFILE_DEFAULT | (PROFILE_GROUNDTRUTH if groundtruth else 0)
               | (PROFILE_HIGH_RATE if high_rate else 0))
    with tempfile.TemporaryDirectory() as d:
        sil = _sil(rate_hz, Path(d), {"SDLOG_PROFILE": profile}, lossless)
        lg_ns: list[int] = []
        imu_ns: list[int] = []
        lg_s, lg_run = _timed(sil, "logger", lg_ns)
        imu_s, imu_run = _timed(sil, "imu", imu_ns)
        logger = sil.ap.module("logger")
        assert isinstance(logger, LoggerModule)
        pack_ns: list[int] = []
        pack = logger.writer._pack

        def timed_pack(items: list[Any], chunk: list[bytes]) -> int:
            t0 = time.perf_counter_ns()
            n = pack(items, chunk)
            pack_ns.append(time.perf_counter_ns() - t0)
            return n

        logger.writer._pack = timed_pack  # type: ignore[method-assign]
        for n in range(ticks):
            sil.step()
            if n % 50 == 0:
                _keep_pilot(sil)
        lg_s.run, imu_s.run = lg_run, imu_run
        logger.close()
        written = logger.writer.written_bytes
        dropouts = logger.writer.dropouts
    per_tick = sum(lg_ns) / 1000.0 / ticks
    run = _stats(lg_ns)
    # Medians resist the preemption spikes of a shared machine: the median run spread over the ticks
    per_tick_median = run["median_us"] * len(lg_ns) / ticks
    inner = statistics.median(x / 1000.0 for x in imu_ns)
    inner_mean = sum(imu_ns) / 1000.0 / len(imu_ns)
    period_us = 1e6 / rate_hz
    return {"rate_hz": rate_hz, "high_rate": high_rate, "groundtruth": groundtruth, "lossless": lossless,
            "ticks": ticks, "logger_run": run,
            "per_tick_us": per_tick, "per_tick_median_us": per_tick_median, "inner_loop_median_us": inner,
            "inner_loop_mean_us": inner_mean, "fraction_of_inner_loop": per_tick / inner_mean,
            "fraction_of_inner_loop_median": per_tick_median / inner, "fraction_of_period": per_tick / period_us,
            "bytes_per_s": written / (ticks / rate_hz), "dropouts": dropouts,
            "writer_pack_per_tick_us": sum(pack_ns) / 1000.0 / ticks}


def whole(seconds: float = 10.0, rate_hz: int = 250, high_rate: bool = False, repeats: int = 3,
          lossless: bool = True) -> dict[str, Any]:
    """Wall time of the hover loop with and without the logger, best of ``repeats`` each (the
    machine is shared: the minimum is the least disturbed run). Closing the log is not timed.
    ``lossless`` (the default) is ``mavfc sil``'s logger; False the real-time one, whose writer
    thread packs under the same GIL."""
    profile = PROFILE_DEFAULT | PROFILE_GROUNDTRUTH | (PROFILE_HIGH_RATE if high_rate else 0)
    best = [math.inf, math.inf]
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            for i, log_dir in enumerate((None, Path(d))):
                sil = _sil(rate_hz, log_dir, {"SDLOG_PROFILE": profile}, lossless)
                t0 = time.perf_counter()
                left = seconds
                while left > 0:
                    sil.run_for(min(0.5, left))
                    _keep_pilot(sil)
                    left -= 0.5
                best[i] = min(best[i], time.perf_counter() - t0)
                if log_dir is not None:
                    sil.ap.module("logger").close()  # type: ignore[attr-defined]
    ticks = seconds * rate_hz
    return {"rate_hz": rate_hz, "high_rate": high_rate, "lossless": lossless, "repeats": repeats,
            "sim_s": seconds, "wall_without_s": best[0],
            "wall_with_s": best[1], "overhead_per_tick_us": (best[1] - best[0]) / ticks * 1e6}


def run_bench(ticks: int = 5000, seconds: float = 10.0) -> dict[str, Any]:
    """What ``mavfc bench`` prints for the logger. Target: the fast path per tick under 10 % of
    the inner loop's time, judged on the real-time logger (the writer thread packs), which is the
    one whose cost lands in a control tick that has a deadline. ``target_met`` compares medians:
    on a shared machine the means carry preemption spikes of other processes (both means are
    reported beside)."""
    default = fast_path(ticks)
    return {"default": default, "default_no_groundtruth": fast_path(ticks, groundtruth=False),
            "default_lockstep": fast_path(ticks, lossless=True), "high_rate": fast_path(ticks, high_rate=True),
            "whole_default": whole(seconds), "whole_realtime": whole(seconds, lossless=False),
            "target_met": default["fraction_of_inner_loop_median"] < 0.10}


if __name__ == "__main__":
    import json

    print(json.dumps(run_bench(), indent=1))
