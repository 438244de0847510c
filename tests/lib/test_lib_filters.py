"""Unit tests for mavfc.lib.filters (first-order and biquad low-pass)."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.filters import LowPass1, LowPass2, alpha_for

EXACT = 1e-12  # algebraic identities
STEADY_TOL = 1e-6  # after many time constants
RESPONSE_TOL = 1e-9  # discrete vs analytic response of an exactly discretised filter
SAMPLE_HZ = 1000.0


# ---------------------------------------------------------------- alpha_for


def test_alpha_for_matches_continuous_time_constant():
    # GIVEN a 10 Hz cutoff and a 1 ms step
    # WHEN the smoothing factor is computed
    alpha = alpha_for(10.0, 0.001)
    # THEN it is the exact zero-order-hold value 1 - exp(-2 pi fc dt)
    assert alpha == pytest.approx(1.0 - math.exp(-2.0 * math.pi * 10.0 * 0.001), abs=EXACT)
    assert 0.0 < alpha < 1.0


@pytest.mark.parametrize("cutoff", [0.0, -5.0, math.nan, math.inf])
def test_alpha_for_disabled_cutoff_is_pass_through(cutoff):
    # GIVEN a cutoff that means "no filter" / WHEN / THEN alpha is 1 (y = x)
    assert alpha_for(cutoff, 0.001) == 1.0


@pytest.mark.parametrize("dt", [0.0, -0.001, math.nan, math.inf])
def test_alpha_for_no_elapsed_time_holds(dt):
    # GIVEN no valid time step / WHEN / THEN alpha is 0: the output does not move
    assert alpha_for(10.0, dt) == 0.0


def test_alpha_for_variable_dt_matches_fixed_rate_response():
    # GIVEN the same 5 Hz filter run with 1 ms steps and with alternating 0.5/1.5 ms steps
    fixed = 0.0
    variable = 0.0
    for _ in range(200):
        fixed += alpha_for(5.0, 0.001) * (1.0 - fixed)
    for k in range(200):
        variable += alpha_for(5.0, 0.0005 if k % 2 else 0.0015) * (1.0 - variable)
    # WHEN both have covered 0.2 s / THEN the exact discretisation makes them agree
    expected = 1.0 - math.exp(-2.0 * math.pi * 5.0 * 0.2)
    assert fixed == pytest.approx(expected, abs=RESPONSE_TOL)
    assert variable == pytest.approx(expected, abs=RESPONSE_TOL)


# ---------------------------------------------------------------- LowPass1


def test_lowpass1_zero_input_gives_zero():
    # GIVEN a fresh filter / WHEN fed zeros / THEN zero out, never NaN
    f = LowPass1(20.0, SAMPLE_HZ)
    for _ in range(100):
        assert f.update(0.0) == 0.0


def test_lowpass1_step_response_is_exponential():
    # GIVEN a 10 Hz filter at 1 kHz
    f = LowPass1(10.0, SAMPLE_HZ)
    # WHEN a unit step is applied for one time constant (tau = 1 / (2 pi 10) s)
    tau = 1.0 / (2.0 * math.pi * 10.0)
    n = 100
    y = 0.0
    for _ in range(n):
        y = f.update(1.0)
    # THEN the output follows 1 - exp(-t / tau) exactly, and converges to the input
    assert y == pytest.approx(1.0 - math.exp(-n / SAMPLE_HZ / tau), abs=RESPONSE_TOL)
    for _ in range(2000):
        y = f.update(1.0)
    assert y == pytest.approx(1.0, abs=STEADY_TOL)


def test_lowpass1_attenuates_above_cutoff():
    # GIVEN a 5 Hz filter / WHEN fed a 100 Hz unit sine / THEN the ripple is well below 1
    f = LowPass1(5.0, SAMPLE_HZ)
    peak = 0.0
    for k in range(3000):
        y = f.update(math.sin(2.0 * math.pi * 100.0 * k / SAMPLE_HZ))
        if k > 2000:
            peak = max(peak, abs(y))
    # first order: |H| ~ fc / f = 0.05 -> allow 0.07
    assert peak < 0.07


@pytest.mark.parametrize("cutoff", [0.0, -1.0])
def test_lowpass1_zero_cutoff_passes_through(cutoff):
    # GIVEN cutoff <= 0 / WHEN fed arbitrary values / THEN output = input
    f = LowPass1(cutoff, SAMPLE_HZ)
    for x in (0.0, 3.5, -2.0, 1e6):
        assert f.update(x) == x


def test_lowpass1_reset_sets_steady_state_and_ignores_nan():
    # GIVEN a filter reset to 2.0
    f = LowPass1(10.0, SAMPLE_HZ)
    f.reset(2.0)
    # WHEN fed 2.0 / THEN no transient
    assert f.update(2.0) == pytest.approx(2.0, abs=EXACT)
    # WHEN fed NaN / THEN the previous output is returned and the state is not poisoned
    assert f.update(math.nan) == pytest.approx(2.0, abs=EXACT)
    assert math.isfinite(f.update(2.0))


def test_lowpass1_set_cutoff_keeps_output():
    # GIVEN a filter settled at 1.0
    f = LowPass1(10.0, SAMPLE_HZ)
    f.reset(1.0)
    # WHEN the cutoff changes / THEN the output does not step
    f.set_cutoff(50.0, SAMPLE_HZ)
    assert f.output == 1.0
    assert f.update(1.0) == pytest.approx(1.0, abs=EXACT)
    assert f.cutoff_hz == 50.0


# ---------------------------------------------------------------- LowPass2


def test_lowpass2_zero_input_gives_zero():
    f = LowPass2(30.0, SAMPLE_HZ)
    for _ in range(100):
        assert f.update(0.0) == 0.0


def test_lowpass2_dc_gain_is_one():
    # GIVEN a 30 Hz biquad / WHEN a unit step settles / THEN the output is 1
    f = LowPass2(30.0, SAMPLE_HZ)
    y = 0.0
    for _ in range(2000):
        y = f.update(1.0)
    assert y == pytest.approx(1.0, abs=STEADY_TOL)


def _sine_gain(f: LowPass2, freq: float) -> float:
    peak = 0.0
    for k in range(4000):
        y = f.update(math.sin(2.0 * math.pi * freq * k / SAMPLE_HZ))
        if k > 3000:
            peak = max(peak, abs(y))
    return peak


def test_lowpass2_is_butterworth_minus_3db_at_cutoff_and_40db_per_decade():
    # GIVEN a 20 Hz biquad at 1 kHz
    # WHEN fed sines at the cutoff and a decade above
    at_cutoff = _sine_gain(LowPass2(20.0, SAMPLE_HZ), 20.0)
    decade = _sine_gain(LowPass2(20.0, SAMPLE_HZ), 200.0)
    # THEN |H(fc)| = 1/sqrt(2) (pre-warped bilinear design) and |H(10 fc)| ~ 1/100
    gain_tol = 0.01  # peak detection on a sampled sine
    assert at_cutoff == pytest.approx(1.0 / math.sqrt(2.0), abs=gain_tol)
    assert decade < 0.012


def test_lowpass2_step_overshoot_is_butterworth():
    # GIVEN a Butterworth biquad / WHEN a unit step / THEN the overshoot is about 4.3 %
    f = LowPass2(20.0, SAMPLE_HZ)
    peak = max(f.update(1.0) for _ in range(1000))
    assert peak == pytest.approx(1.043, abs=0.005)


@pytest.mark.parametrize("cutoff", [0.0, -3.0, 500.0, 800.0])
def test_lowpass2_disabled_cutoff_passes_through(cutoff):
    # GIVEN cutoff <= 0 or >= Nyquist / WHEN / THEN output = input
    f = LowPass2(cutoff, SAMPLE_HZ)
    for x in (0.0, 1.0, -7.25):
        assert f.update(x) == x


def test_lowpass2_reset_is_steady_state_and_nan_is_ignored():
    # GIVEN a biquad reset to -3
    f = LowPass2(25.0, SAMPLE_HZ)
    f.reset(-3.0)
    # WHEN fed -3 / THEN no transient at all
    for _ in range(10):
        assert f.update(-3.0) == pytest.approx(-3.0, abs=1e-9)
    # WHEN fed NaN / THEN the last output comes back and the state stays finite
    assert f.update(math.nan) == pytest.approx(-3.0, abs=1e-9)
    assert f.update(-3.0) == pytest.approx(-3.0, abs=1e-9)


def test_lowpass2_set_cutoff_keeps_output():
    # GIVEN a biquad settled at 0.5
    f = LowPass2(25.0, SAMPLE_HZ)
    f.reset(0.5)
    # WHEN the cutoff changes live / THEN the output stays put
    f.set_cutoff(80.0, SAMPLE_HZ)
    for _ in range(10):
        assert f.update(0.5) == pytest.approx(0.5, abs=1e-9)
