"""Unit tests for mavfc.lib.pid.Pid."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.pid import Pid

EXACT = 1e-12
DT = 0.004  # 250 Hz
CONVERGED_TOL = 1e-3  # closed-loop error after settling
INTEGRATOR_TOL = 1e-3


def test_zero_input_gives_zero_output():
    # GIVEN a PID with all terms on
    pid = Pid(kp=2.0, ki=1.0, kd=0.1, integrator_limit=1.0, output_limit=2.0, d_cutoff_hz=20.0)
    # WHEN setpoint = measurement = 0 for a while
    outs = [pid.update(0.0, 0.0, DT) for _ in range(100)]
    # THEN zero out and zero integrator, never NaN
    assert all(o == 0.0 for o in outs)
    assert pid.integrator == 0.0


def test_default_pid_outputs_zero():
    # GIVEN the default (all-zero gains) PID / WHEN fed an error / THEN zero
    pid = Pid()
    assert pid.update(1.0, -2.0, DT) == 0.0


def test_proportional_only():
    # GIVEN kp = 3 / WHEN error = 0.5 / THEN output = 1.5
    pid = Pid(kp=3.0)
    assert pid.update(1.0, 0.5, DT) == pytest.approx(1.5, abs=EXACT)


def test_integrator_accumulates_ki_error_dt():
    # GIVEN ki = 2 and a constant error of 0.5
    pid = Pid(ki=2.0)
    # WHEN 10 steps of DT
    for _ in range(10):
        out = pid.update(0.5, 0.0, DT)
    # THEN I = sum(ki e dt) = 10 * 2 * 0.5 * DT, and the output uses the updated integrator
    assert pid.integrator == pytest.approx(10 * 2.0 * 0.5 * DT, abs=EXACT)
    assert out == pytest.approx(pid.integrator, abs=EXACT)


def test_closed_loop_pi_rejects_constant_disturbance():
    # GIVEN an integrator plant x' = u + d with a constant disturbance d = -0.3
    pid = Pid(kp=4.0, ki=4.0)
    x = 0.0
    d = -0.3
    # WHEN the PI loop tracks a setpoint of 1.0 for 10 s
    for _ in range(int(10.0 / DT)):
        u = pid.update(1.0, x, DT)
        x += (u + d) * DT
    # THEN the error vanishes and the integrator has learned -d
    assert x == pytest.approx(1.0, abs=CONVERGED_TOL)
    assert pid.integrator == pytest.approx(-d, abs=INTEGRATOR_TOL)


def test_closed_loop_pd_on_double_integrator_converges():
    # GIVEN a double-integrator plant x'' = u (position loop) with D from the measured velocity
    pid = Pid(kp=4.0, kd=3.0)
    x, v = 0.0, 0.0
    # WHEN it tracks 2.0 for 10 s
    for _ in range(int(10.0 / DT)):
        u = pid.update(2.0, x, DT, measurement_rate=v)
        v += u * DT
        x += v * DT
    # THEN it settles on the setpoint
    assert x == pytest.approx(2.0, abs=CONVERGED_TOL)
    assert v == pytest.approx(0.0, abs=CONVERGED_TOL)


def test_integrator_clamped_to_limit():
    # GIVEN an integrator limit of 0.2 / WHEN a large error persists / THEN I stops at 0.2
    pid = Pid(ki=10.0, integrator_limit=0.2)
    for _ in range(1000):
        pid.update(1.0, 0.0, DT)
    assert pid.integrator == pytest.approx(0.2, abs=EXACT)
    for _ in range(1000):
        pid.update(-1.0, 0.0, DT)
    assert pid.integrator == pytest.approx(-0.2, abs=EXACT)


def test_output_clamped_to_limit():
    # GIVEN an output limit of 1 / WHEN P alone asks for 5 / THEN the output is 1
    pid = Pid(kp=5.0, output_limit=1.0)
    assert pid.update(1.0, 0.0, DT) == 1.0
    assert pid.update(-1.0, 0.0, DT) == -1.0
    assert pid.last_output == -1.0


def test_saturation_flag_blocks_integration_in_that_direction():
    # GIVEN the mixer reports positive saturation
    pid = Pid(ki=1.0)
    # WHEN a positive error persists / THEN the integrator does not grow
    for _ in range(100):
        pid.update(1.0, 0.0, DT, saturation=1)
    assert pid.integrator == 0.0
    # WHEN the error turns negative under the same flag / THEN it may unwind
    pid.update(-1.0, 0.0, DT, saturation=1)
    assert pid.integrator == pytest.approx(-DT, abs=EXACT)
    # AND negative saturation blocks negative integration
    pid.reset()
    for _ in range(100):
        pid.update(-1.0, 0.0, DT, saturation=-1)
    assert pid.integrator == 0.0


def _overshoot_after_saturated_stretch(protected: bool) -> float:
    """Plant x' = clamp(u, +-0.5). Setpoint 5 for 3 s (actuator saturated throughout), then 0.
    Returns the peak x reached after the setpoint went back to 0."""
    pid = Pid(kp=1.0, ki=2.0)
    x = 0.0
    peak = 0.0
    for k in range(int(20.0 / DT)):
        sp = 5.0 if k * DT < 3.0 else 0.0
        flag = 0
        if protected:
            out = pid.last_output
            flag = 1 if out > 0.5 else (-1 if out < -0.5 else 0)  # what a mixer would report
        u = max(-0.5, min(0.5, pid.update(sp, x, DT, saturation=flag)))
        x += u * DT
        if sp == 0.0:
            peak = max(peak, x)
    return peak


def test_anti_windup_flag_limits_overshoot_after_saturation():
    # GIVEN a PI loop driving a rate-limited actuator through a long saturated stretch
    # WHEN the setpoint comes back / THEN with the saturation flag the vehicle barely keeps going,
    # without it the wound-up integrator carries it much further
    protected = _overshoot_after_saturated_stretch(True)
    unprotected = _overshoot_after_saturated_stretch(False)
    start = 1.5  # x at the moment of the step back (0.5 /s for 3 s)
    assert protected < start + 0.3
    assert unprotected > start + 1.0


def test_conditional_integration_when_output_clamped():
    # GIVEN an output limit that P already exceeds
    pid = Pid(kp=10.0, ki=1.0, output_limit=1.0)
    # WHEN the error persists / THEN the integrator stays at zero (no wind-up behind the clamp)
    for _ in range(500):
        assert pid.update(1.0, 0.0, DT) == 1.0
    assert pid.integrator == 0.0


def test_no_derivative_kick_on_setpoint_step():
    # GIVEN a PD loop with a steady measurement
    pid = Pid(kp=1.0, kd=0.5)
    pid.update(0.0, 0.0, DT)
    # WHEN the setpoint steps by 1 / THEN only kp * step appears (D acts on the measurement)
    assert pid.update(1.0, 0.0, DT) == pytest.approx(1.0, abs=EXACT)


def test_derivative_on_measurement_sign_and_value():
    # GIVEN kd = 0.5 and a measurement rising by 0.01 per DT
    pid = Pid(kd=0.5)
    pid.update(0.0, 0.0, DT)
    # WHEN it rises / THEN D = -kd * rate = -0.5 * 0.01 / DT
    assert pid.update(0.0, 0.01, DT) == pytest.approx(-0.5 * 0.01 / DT, abs=1e-9)


def test_first_call_has_no_derivative_spike():
    # GIVEN a fresh PID with a large kd and a non-zero measurement
    pid = Pid(kd=10.0)
    # WHEN the first call comes / THEN D = 0 (no previous sample), not kd * x / dt
    assert pid.update(0.0, 5.0, DT) == 0.0
    # AND the same after reset
    pid.update(0.0, 6.0, DT)
    pid.reset()
    assert pid.update(0.0, -3.0, DT) == 0.0


def test_measurement_rate_used_when_finite():
    # GIVEN a supplied measurement rate / WHEN finite / THEN D = -kd * rate directly
    pid = Pid(kd=2.0)
    assert pid.update(0.0, 0.0, DT, measurement_rate=0.25) == pytest.approx(-0.5, abs=EXACT)


def test_d_filter_attenuates_noise():
    # GIVEN D from a measurement alternating +-0.01 every sample (Nyquist noise)
    raw = Pid(kd=1.0)
    filtered = Pid(kd=1.0, d_cutoff_hz=10.0)
    peak_raw = peak_filtered = 0.0
    for k in range(500):
        m = 0.01 if k % 2 else -0.01
        a = raw.update(0.0, m, DT)
        b = filtered.update(0.0, m, DT)
        if k > 100:
            peak_raw = max(peak_raw, abs(a))
            peak_filtered = max(peak_filtered, abs(b))
    # WHEN / THEN the 10 Hz first-order filter cuts the Nyquist-rate noise to alpha / (2 - alpha)
    # of its amplitude (the steady state of y += alpha (x - y) with x alternating), about 1/8
    assert peak_raw == pytest.approx(0.02 / DT, rel=1e-9)
    alpha = 1.0 - math.exp(-2.0 * math.pi * 10.0 * DT)
    assert peak_filtered == pytest.approx(peak_raw * alpha / (2.0 - alpha), rel=1e-6)
    assert peak_filtered < peak_raw / 7.0


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf])
def test_invalid_dt_returns_last_output(dt):
    # GIVEN a PID with some state
    pid = Pid(kp=1.0, ki=1.0)
    last = pid.update(1.0, 0.0, DT)
    integ = pid.integrator
    # WHEN dt is invalid / THEN the last output comes back, state unchanged, no NaN
    assert pid.update(5.0, 0.0, dt) == last
    assert pid.integrator == integ


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_measurement_holds_last_output(bad):
    # GIVEN a running PID / WHEN the measurement is non-finite / THEN hold, no state change
    pid = Pid(kp=1.0, ki=1.0, kd=0.1)
    last = pid.update(1.0, 0.2, DT)
    integ = pid.integrator
    assert pid.update(1.0, bad, DT) == last
    assert pid.integrator == integ
    # AND the next good sample gives a finite output (prev measurement not poisoned)
    assert math.isfinite(pid.update(1.0, 0.2, DT))


def test_feedforward_added_and_nan_feedforward_is_zero():
    # GIVEN kp = 1 / WHEN feed-forward 0.3 / THEN added to the output
    pid = Pid(kp=1.0, output_limit=10.0)
    assert pid.update(1.0, 0.0, DT, feedforward=0.3) == pytest.approx(1.3, abs=EXACT)
    # WHEN feed-forward is NaN (unset) / THEN it counts as 0
    assert pid.update(1.0, 0.0, DT, feedforward=math.nan) == pytest.approx(1.0, abs=EXACT)


def test_reset_seeds_integrator_clamped():
    # GIVEN a limit of 0.5 / WHEN reset with 2.0 / THEN I = 0.5, last_output = 0.5
    pid = Pid(ki=1.0, integrator_limit=0.5)
    pid.reset(2.0)
    assert pid.integrator == 0.5
    assert pid.last_output == 0.5
    # AND a zero-error update keeps producing it (bumpless hand-over)
    assert pid.update(0.0, 0.0, DT) == 0.5


def test_set_limits_clamps_existing_integrator():
    # GIVEN I = 1 / WHEN the limit drops to 0.25 / THEN I is clamped at once
    pid = Pid(ki=1.0)
    pid.reset(1.0)
    pid.set_limits(0.25, math.inf)
    assert pid.integrator == 0.25
