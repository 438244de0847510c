"""Sensor failure detection (mavfc.lib.sensor_checks): each fault declared, held, and cleared."""

from __future__ import annotations

import math
import random

from mavfc.lib.sensor_checks import (
    ACCEL,
    BARO,
    ERR_DENSITY,
    GYRO,
    MAG,
    STALE,
    TIMEOUT,
    CheckConfig,
    MagStrengthCheck,
    SensorCheck,
    fail_text,
    preflight_text,
)

DT = 20_000  # the monitor's 50 Hz


def _feed(chk: SensorCheck, t0: int, n: int, value=None, rng=None):  # type: ignore[no-untyped-def]
    """n samples from t0, noisy around ``value`` (or exactly ``value`` when rng is None); returns the
    time after the last and the evaluate() results."""
    changes = []
    t = t0
    for _ in range(n):
        v = value if rng is None else tuple(x + rng.gauss(0.0, 0.01) for x in value)
        chk.sample(t, v)
        changes.append(chk.evaluate(t))
        t += DT
    return t, changes


def test_healthy_noisy_data_stays_healthy_and_absent_sensor_is_not_failed() -> None:
    rng = random.Random(1)
    chk = SensorCheck(GYRO)
    assert not chk.present and not chk.healthy and not chk.evaluate(0)
    _, changes = _feed(chk, 0, 500, (0.0, 0.0, 0.0), rng)
    assert chk.healthy and not any(changes)


def test_timeout_declared_after_the_limit_and_cleared_after_recover_time() -> None:
    rng = random.Random(2)
    chk = SensorCheck(GYRO)
    t, _ = _feed(chk, 0, 10, (0.1, 0.0, 0.0), rng)
    last = t - DT
    assert not chk.evaluate(last + GYRO.timeout_us)  # exactly at the limit: not yet
    assert chk.evaluate(last + GYRO.timeout_us + 1) and chk.fault == TIMEOUT
    assert "no data for 0.2 s" in chk.detail
    t = last + 500_000
    chk.sample(t, (0.1, 0.01, 0.0))
    assert not chk.evaluate(t) and chk.fault == TIMEOUT  # one good sample does not clear it
    t2, changes = _feed(chk, t + DT, 60, (0.1, 0.0, 0.0), rng)
    assert any(changes) and chk.healthy  # cleared once recover_us (1 s) of good data passed


def test_repeated_sample_time_is_not_new_data() -> None:
    chk = SensorCheck(BARO)
    chk.sample(0, (488.0,))
    for _ in range(100):
        chk.sample(0, (488.0,))  # the driver re-published the same sample
    assert chk.evaluate(BARO.timeout_us + 1) and chk.fault == TIMEOUT


def test_stale_identical_samples_after_the_data_moved() -> None:
    rng = random.Random(3)
    chk = SensorCheck(MAG)
    t, _ = _feed(chk, 0, 20, (0.2, 0.0, 0.4), rng)
    frozen = (0.21, 0.01, 0.41)
    t, changes = _feed(chk, t, MAG.stale_samples, frozen)  # the first is new, then stale_samples - 1 equal
    assert chk.healthy
    chk.sample(t, frozen)
    assert chk.evaluate(t) and chk.fault == STALE and fail_text("mag", chk.fault) == "Compass #0 fail: STALE!"


def test_data_that_never_changed_is_a_perfect_simulated_sensor_not_stale() -> None:
    chk = SensorCheck(BARO)
    _feed(chk, 0, 200, (488.0,))
    assert chk.healthy


def test_implausible_values_declared_by_density_one_glitch_is_not() -> None:
    rng = random.Random(4)
    chk = SensorCheck(ACCEL)
    t, _ = _feed(chk, 0, 20, (0.0, 0.0, -9.8), rng)
    chk.sample(t, (math.nan, 0.0, -9.8))  # one glitch
    assert not chk.evaluate(t)
    t, _ = _feed(chk, t + DT, 20, (0.0, 0.0, -9.8), rng)
    assert chk.healthy
    for bad in ((1e3, 0.0, 0.0), (math.inf, 0.0, 0.0), (0.0, -200.0, 0.0)):
        assert chk.implausible(bad)
    for k in range(ACCEL.err_samples):
        chk.sample(t, (300.0 * (k + 1), 0.0, -9.8))
        t += DT
    assert chk.evaluate(t) and chk.fault == ERR_DENSITY and "out of range" in chk.detail


def test_gyro_saturation_and_accel_bounds() -> None:
    gyro, accel = SensorCheck(GYRO), SensorCheck(ACCEL)
    assert not gyro.implausible((30.0, 0.0, 0.0)) and gyro.implausible((35.0, 0.0, 0.0))  # 2000 deg/s
    assert not accel.implausible((0.0, 0.0, 0.0))  # free fall is a real reading
    assert not accel.implausible((150.0, -150.0, 150.0)) and accel.implausible((0.0, 0.0, 157.0))  # 16 g
    norm = SensorCheck(CheckConfig(timeout_us=1, norm_max=1.0))
    assert norm.implausible((0.8, 0.8, 0.0)) == "norm 1.1" and not norm.implausible((0.5, 0.5, 0.5))


def test_baro_jump_is_an_error_sample_a_step_that_stays_is_not_a_failure() -> None:
    rng = random.Random(5)
    chk = SensorCheck(BARO)
    t, _ = _feed(chk, 0, 20, (488.0,), rng)
    t, _ = _feed(chk, t, 50, (530.0,), rng)  # one 42 m step, then steady: the estimator re-references
    assert chk.healthy
    for k in range(BARO.err_samples):
        chk.sample(t, (488.0 + (-1) ** k * 500.0,))
        t += DT
    assert chk.evaluate(t) and chk.fault == ERR_DENSITY and "jump" in chk.detail


def test_mag_strength_reference_learned_then_inconsistency_declared() -> None:
    rng = random.Random(6)
    m = MagStrengthCheck(0.2, ref_samples=25, fail_samples=5)
    for _ in range(30):
        assert m.check((0.21 + rng.gauss(0, 0.005), 0.01, 0.43)) == ""
    assert abs(m.reference - math.hypot(0.21, 0.01, 0.43)) < 0.01
    assert m.check((0.5, 0.01, 0.6)) == ""  # interference, not yet 5 samples
    for _ in range(3):
        m.check((0.5, 0.01, 0.6))
    why = m.check((0.5, 0.01, 0.6))
    assert why.startswith("0.78 G vs 0.48")
    assert m.check((0.21, 0.01, 0.43)) == ""  # one good sample resets the run


def test_mag_outside_the_earth_range_is_inconsistent_even_before_a_reference() -> None:
    m = MagStrengthCheck(0.2, fail_samples=3)
    whys = [m.check((2.0, 0.0, 0.0)) for _ in range(3)]
    assert whys[:2] == ["", ""] and "vs 0.45" in whys[2] and math.isnan(m.reference)


def test_preflight_wording() -> None:
    assert preflight_text("gyro", TIMEOUT, "") == "Preflight Fail: no valid data from Gyro 0 (TIMEOUT)"
    assert preflight_text("mag", "INCONSISTENT", "") == "Preflight Fail: Strong magnetic interference"
    assert fail_text("baro", ERR_DENSITY) == "Baro #0 fail: ERR DNST!"


def test_sample_judges_each_value_exactly_as_implausible_does_at_the_bounds() -> None:
    """sample() skips implausible() for the usual in-range sample (one comparison per value); at and
    beyond the bounds, and for configurations without a finite range or with a norm bound, its
    verdict (bad samples counted towards ERR DNST) must be implausible()'s."""
    configs = (GYRO, BARO, CheckConfig(timeout_us=10**9), CheckConfig(timeout_us=10**9, max_abs=2.0, norm_max=3.0),
               CheckConfig(timeout_us=10**9, max_abs=0.0))
    for cfg in configs:
        lim = cfg.max_abs
        edges = (0.0, -0.0, 1.0, lim, -lim, math.nextafter(lim, math.inf), -math.nextafter(lim, math.inf),
                 2.9, math.inf, -math.inf, math.nan)
        for v in edges:
            for values in ((v,), (0.5, v, -0.5), (v, v, v)):
                chk = SensorCheck(cfg)
                why = chk.implausible(values)
                for k in range(cfg.err_samples):
                    chk.sample(k * DT, values)
                assert (chk._raw == ERR_DENSITY) == bool(why), (cfg, values, why)
                if why:
                    assert chk._raw_detail == why
