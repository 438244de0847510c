"""``mavfc bench``: what the inner loop costs and how fast SIL runs.

(a) Inner-loop cost: the IMU module's run, which drives IMU -> AHRS -> attitude -> rate -> mixer
synchronously through the bus, timed one tick at a time (median and p99), two ways:
  * ``in_sil``: while the vehicle hovers in SIL with sensor feedback; the simulator and the slow
    modules run between the timed calls (not counted), so every tick starts with cold caches;
  * ``replay``: the same chain, same state, fed back-to-back with IMU samples recorded from that
    hover (the tight-loop figure, comparable to perf-anchors A15's 11 us hand-written chain).

(b) Real-time factor: simulated seconds per wall second for a hover with the whole stack (all
modules, ``estimator`` feedback: the error-state Kalman filter, no truth in the loop; physics at 1 kHz),
at 250 Hz and 1 kHz control.

Each figure is judged against issue 9's target (:data:`TARGETS`): the back-to-back median (the
tight-loop figure) against <= 15 us, the real-time factors against >= 60x (250 Hz) and >= 25x
(1 kHz). The machine is shared and noisy, so each is measured ``repeats`` times: the judged value
is the median of the rounds, the range is reported beside it, and so is the load average.
"""

from __future__ import annotations

import gc
import os
import statistics
import time

from mavfc.msgs import CommandId, NavState, PilotSetpoint, VehicleCommand

from .reference_chain import reference_chain_us
from .sil import Sil, SilConfig

#: Issue 9's targets: (value key, comparison, target, unit).
TARGETS = {
    "inner_loop": ("replay_median_us", "<=", 15.0, "us"),
    "rtf_250": ("rtf", ">=", 60.0, "x"),
    "rtf_1000": ("rtf", ">=", 25.0, "x"),
}


def judge(entry: dict[str, object], key: str) -> dict[str, object]:
    """Add ``target``, ``target_op`` and ``met`` to one bench entry."""
    field, op, target, _ = TARGETS[key]
    value = float(entry[field])  # type: ignore[arg-type]
    entry["target"] = target
    entry["target_op"] = op
    entry["met"] = value <= target if op == "<=" else value >= target
    return entry


def _hover(sil: Sil) -> None:
    now = sil.clock.now_us()
    sil.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
    cmd = sil.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))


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
    out = {"ticks": len(us), "median_us": statistics.median(us), "p99_us": us[int(0.99 * (len(us) - 1))],
           "rate_hz": rate_hz}
    # replay: record samples, then push them through the chain back-to-back at the same sim time
    recorded: list = []
    src = imu.module._source

    class Recorder:
        def read(self):  # type: ignore[no-untyped-def]
            smp = src.read()
            if smp is not None:
                recorded.append(smp)
            return smp

    imu.module._source = Recorder()
    for _ in range(min(ticks, 2000)):
        sil.step()
    period = sil.period_us
    t_base = sil.clock.now_us()

    # Stamped before timing: re-stamping a sample (NamedTuple._replace, ~1 us) is the bench's
    # work, not the autopilot's, and used to be counted in the replay figure.
    stamped = [recorded[i % len(recorded)]._replace(timestamp_sample_us=t_base + (i + 1) * period)
               for i in range(ticks)]

    class Replay:
        """A HAL source like the simulator's (a Python ``read`` handing out the next sample)."""

        __slots__ = ("_next",)

        def __init__(self) -> None:
            self._next = iter(stamped).__next__

        def read(self):  # type: ignore[no-untyped-def]
            return self._next()

    imu.module._source = Replay()
    rep = []
    for _ in range(ticks):
        sil.clock.advance_us(period)
        t0 = pc()
        inner()
        rep.append(pc() - t0)
    imu.module._source = src
    r = sorted(x / 1000.0 for x in rep)
    out["replay_median_us"] = statistics.median(r)
    out["replay_p99_us"] = r[int(0.99 * (len(r) - 1))]
    # the hand-written float chain on the same samples, same round (sim/reference_chain.py)
    ref = reference_chain_us([(s.gyro_frd_rad_s, s.accel_frd_m_s2) for s in recorded], ticks, period)
    out["reference_chain_us"] = ref
    out["ratio_to_reference"] = out["replay_median_us"] / ref
    return out


def rtf(seconds: float, rate_hz: int, physics_hz: int = 1000) -> dict[str, float]:
    sil = Sil(SilConfig(rate_hz=rate_hz, physics_hz=physics_hz, feedback="estimator"))
    sil.run_for(0.5)  # first GPS fix before arming
    _hover(sil)
    # The previous part's garbage is collected first: the first full collection of a process that
    # has just run the inner-loop part (its recorded samples and replay lists) cost the first round
    # up to a fifth of its speed (51.7x against 63.9-65.4x the rounds after, seeds and code the same).
    # The collector stays on while timing, as it is in flight.
    gc.collect()
    t0, c0 = time.perf_counter(), time.thread_time()
    left = seconds
    while left > 0:
        chunk = min(0.5, left)
        sil.run_for(chunk)
        _keep_pilot(sil)
        left -= chunk
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    # the CPU-time figure beside the judged wall-clock one: on a shared machine it moves less with the load
    return {"rate_hz": rate_hz, "physics_hz": physics_hz, "sim_s": seconds, "wall_s": wall,
            "rtf": seconds / wall, "cpu_s": cpu, "rtf_cpu": seconds / cpu if cpu > 0 else float("nan")}


def _rounds(runs: list[dict[str, float]], keys: tuple[str, ...]) -> dict[str, object]:
    """The median round of each key, with the range and every round kept."""
    out: dict[str, object] = dict(runs[len(runs) // 2])
    for k in keys:
        vals = [r[k] for r in runs]
        out[k] = statistics.median(vals)
        out[f"{k}_range"] = [min(vals), max(vals)]
        out[f"{k}_rounds"] = vals
    out["repeats"] = len(runs)
    return out


def run_bench(seconds: float = 60.0, ticks: int = 5000, repeats: int = 3) -> dict[str, object]:
    """Inner loop and RTF, ``repeats`` rounds each, interleaved so every figure meets the same load."""
    load_start = os.getloadavg()
    repeats = max(1, int(repeats))
    loops, r250, r1k = [], [], []
    for _ in range(repeats):
        loops.append(inner_loop(ticks))
        r250.append(rtf(seconds, 250))
        r1k.append(rtf(seconds, 1000))
    il = judge(_rounds(loops, ("replay_median_us", "replay_p99_us", "median_us", "p99_us", "reference_chain_us",
                               "ratio_to_reference")), "inner_loop")
    keys = ("rtf", "wall_s", "rtf_cpu")
    rt = [judge(_rounds(r250, keys), "rtf_250"), judge(_rounds(r1k, keys), "rtf_1000")]
    return {"inner_loop": il, "rtf": rt,
            "load_average": {"start": list(load_start), "end": list(os.getloadavg())}}
