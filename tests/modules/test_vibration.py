"""The vibration module on a bare bus: every IMU sample reaches the metrics through the queued
topic, at 1 kHz against its 25 Hz run; a lost batch restarts the differences; the published
record is what VIBRATION reports."""

from __future__ import annotations

import math
import random

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.lib.vibration import VibrationMetrics
from mavfc.loop import Autopilot
from mavfc.modules.vibration import VibrationModule
from mavfc.msgs import SensorImu

G16 = 16 * 9.80665


def _samples(n: int, rate_hz: float, seed: int = 1) -> list[tuple[int, tuple[float, ...], tuple[float, ...]]]:
    rng = random.Random(seed)
    dt = round(1e6 / rate_hz)
    return [((k + 1) * dt, tuple(rng.gauss(0.0, 0.02) for _ in range(3)),
             (rng.gauss(0.0, 0.3), rng.gauss(0.0, 0.3), -9.81 + rng.gauss(0.0, 0.3))) for k in range(n)]


def _run(samples, rate_hz: float, skip: range = range(0)):  # type: ignore[no-untyped-def]
    ap = Autopilot(Hal(), LockstepClock(), [VibrationModule], param_overrides={"IMU_RATE_HZ": rate_hz})
    pub = ap.bus.publication("sensor_imu")
    for k, (t, g, a) in enumerate(samples):
        ap.clock.set_us(t)
        if k not in skip:
            pub.publish(SensorImu(t, t, g, a, 30.0))
        ap.tick()
    return ap.bus.latest("vehicle_imu_status")


@pytest.mark.parametrize("rate_hz", [250.0, 1000.0])
def test_every_sample_is_seen_and_the_metrics_are_the_lib_s(rate_hz: float) -> None:
    samples = _samples(3000, rate_hz)
    st = _run(samples, rate_hz)
    ref = VibrationMetrics(G16 * 0.99)
    for _, g, a in samples:
        ref.update(g, a)  # type: ignore[arg-type]
    assert st.samples == 3000  # none lost to the 25 Hz batches, even at 1 kHz
    assert (st.accel_vibration_m_s2, st.gyro_vibration_rad_s, st.gyro_coning_rad2_s2) == pytest.approx(
        (ref.accel, ref.gyro, ref.coning), rel=1e-12)
    assert st.accel_clipping == (0, 0, 0)
    assert st.accel_vibration_m_s2 == pytest.approx(0.3 * math.sqrt(2) * math.sqrt(8 / math.pi), rel=0.05)


def test_a_gap_in_the_samples_restarts_the_differences() -> None:
    """Samples 1000-1099 never published (a stalled driver): the sample after the gap is not
    differenced against the one before it, so a step across the gap does not read as vibration."""
    samples = _samples(1500, 250.0)
    t, g, _ = samples[1100]
    samples[1100] = (t, g, (0.0, 0.0, 50.0))  # far from the last sample before the gap
    gap = _run(samples, 250.0, skip=range(1000, 1100))
    ref = VibrationMetrics(G16 * 0.99)
    for k, (_, g, a) in enumerate(samples):
        if k == 1100:
            ref.restart()
        if k not in range(1000, 1100):
            ref.update(g, a)  # type: ignore[arg-type]
    assert gap.samples == 1400
    assert gap.accel_vibration_m_s2 == pytest.approx(ref.accel, rel=1e-12)
