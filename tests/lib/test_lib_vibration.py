"""PX4's IMU vibration metrics, alone: what each one reads for noise, steady motion and coning."""

from __future__ import annotations

import math
import random

import pytest

from mavfc.lib.vibration import VibrationMetrics

G16 = 16 * 9.80665


def test_white_noise_reads_the_mean_norm_of_consecutive_differences() -> None:
    """Gaussian noise of sigma per axis: consecutive differences have sigma*sqrt(2) per axis, and
    the mean norm of a 3-D Gaussian is sigma' * sqrt(8/pi). The metric settles there (0.99 / 0.01)."""
    m = VibrationMetrics(G16)
    rng = random.Random(3)
    sigma_a, sigma_g = 0.3, 0.02
    vals = []
    for k in range(6000):
        m.update(tuple(rng.gauss(0.0, sigma_g) for _ in range(3)),  # type: ignore[arg-type]
                 (rng.gauss(0.0, sigma_a), rng.gauss(0.0, sigma_a), -9.81 + rng.gauss(0.0, sigma_a)))
        if k > 1000:
            vals.append((m.accel, m.gyro))
    expect = math.sqrt(2.0) * math.sqrt(8.0 / math.pi)
    assert sum(v[0] for v in vals) / len(vals) == pytest.approx(sigma_a * expect, rel=0.03)
    assert sum(v[1] for v in vals) / len(vals) == pytest.approx(sigma_g * expect, rel=0.03)
    assert m.samples == 6000 and m.clipping == [0, 0, 0]


def test_steady_flight_reads_nothing_and_a_fixed_axis_rotation_has_no_coning() -> None:
    m = VibrationMetrics(G16)
    for k in range(2000):  # a slow climb in rotation about a fixed axis, accel ramping gently
        w = 0.5 + 1e-4 * k
        m.update((0.0, 0.0, w), (0.0, 0.0, -9.81 - 1e-4 * k))
    assert m.accel == pytest.approx(1e-4, rel=1e-3) and m.gyro == pytest.approx(1e-4, rel=1e-3)
    assert m.coning == 0.0


def test_coning_reads_the_cross_product_of_consecutive_rates() -> None:
    """A rate vector of size w turning by d per sample: |w[k] x w[k-1]| = w^2 sin d."""
    m = VibrationMetrics(G16)
    w, d = 2.0, 0.05
    for k in range(3000):
        m.update((w * math.cos(d * k), w * math.sin(d * k), 0.0), (0.0, 0.0, -9.81))
    assert m.coning == pytest.approx(w * w * math.sin(d), rel=1e-6)
    assert m.gyro == pytest.approx(2.0 * w * math.sin(d / 2.0), rel=1e-6)  # the chord


def test_clipping_is_counted_per_axis_and_a_restart_skips_the_difference_across_a_gap() -> None:
    m = VibrationMetrics(G16)
    m.update((0.0, 0.0, 0.0), (G16, 0.0, -9.81))
    m.update((0.0, 0.0, 0.0), (G16, -G16, -9.81))
    assert m.clipping == [2, 1, 0]
    m.restart()
    m.update((0.0, 0.0, 0.0), (0.0, 0.0, 100.0))  # far from the last sample: no difference taken
    assert m.accel == pytest.approx(0.01 * G16)  # only the one from the first pair
