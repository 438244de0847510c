"""Unit tests for mavfc.lib.rate_control.RateControl (PX4 rate_control_test style)."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.rate_control import RateControl

EXACT = 1e-12
DT = 0.001  # 1 kHz
CONVERGED_TOL = 1e-3  # rad/s after settling
NAN = math.nan


def _controller(kp=(0.5, 0.5, 0.3), ki=(0.4, 0.4, 0.2), kd=(0.0, 0.0, 0.0)) -> RateControl:
    rc = RateControl()
    rc.set_gains(kp, ki, kd)
    rc.set_integrator_limits((0.3, 0.3, 0.3))
    rc.set_output_limit(1.0)
    return rc


def test_zero_input_gives_zero_torque():
    # GIVEN a configured rate controller
    rc = _controller(kd=(0.01, 0.01, 0.0))
    rc.set_d_cutoff(30.0)
    # WHEN rates and setpoints are all zero
    outs = [rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT) for _ in range(50)]
    # THEN zero torque, zero integrators, no NaN
    assert all(o == (0.0, 0.0, 0.0) for o in outs)
    assert rc.integrator == (0.0, 0.0, 0.0)


def test_default_controller_outputs_zero():
    # GIVEN no gains set / WHEN an error / THEN zero torque
    assert RateControl().update((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), DT) == (0.0, 0.0, 0.0)


def test_proportional_per_axis_and_signs():
    # GIVEN P only, distinct gains per axis
    rc = _controller(kp=(1.0, 2.0, 3.0), ki=(0.0, 0.0, 0.0))
    # WHEN each axis has a +0.1 rad/s rate error / THEN torque = kp * error, positive
    t = rc.update((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), DT)
    assert t == pytest.approx((0.1, 0.2, 0.3), abs=EXACT)


def test_nan_setpoint_component_holds_zero_rate():
    # GIVEN P only / WHEN the yaw setpoint is NaN and the vehicle yaws at 0.2 rad/s
    rc = _controller(kp=(1.0, 1.0, 1.0), ki=(0.0, 0.0, 0.0))
    t = rc.update((0.0, 0.0, 0.2), (0.1, NAN, NAN), DT)
    # THEN roll follows its setpoint and pitch/yaw are driven to zero rate
    assert t == pytest.approx((0.1, 0.0, -0.2), abs=EXACT)


def test_closed_loop_against_ideal_inertia_converges():
    # GIVEN a plant with unit inertia and a constant disturbance torque per axis
    rc = _controller(kp=(5.0, 5.0, 5.0), ki=(5.0, 5.0, 5.0))
    dist = (0.05, -0.05, 0.02)
    w = [0.0, 0.0, 0.0]
    sp = (0.5, -0.3, 0.2)
    # WHEN the loop runs for 5 s: w' = torque + disturbance
    for _ in range(int(5.0 / DT)):
        t = rc.update(tuple(w), sp, DT)
        for i in range(3):
            w[i] += (t[i] + dist[i]) * DT
    # THEN the rates track the setpoint and the integrators cancel the disturbance
    assert w == pytest.approx(list(sp), abs=CONVERGED_TOL)
    assert rc.integrator == pytest.approx(tuple(-d for d in dist), abs=1e-3)


def test_integrator_limit():
    # GIVEN a huge ki / WHEN a persistent error / THEN each integrator stops at its limit
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(100.0, 100.0, 100.0))
    rc.set_integrator_limits((0.1, 0.2, 0.05))
    for _ in range(1000):
        rc.update((0.0, 0.0, 0.0), (1.0, -1.0, 1.0), DT)
    assert rc.integrator == pytest.approx((0.1, -0.2, 0.05), abs=EXACT)


def test_output_limit_and_conditional_integration():
    # GIVEN an output limit of 0.2 that P alone exceeds
    rc = _controller(kp=(1.0, 1.0, 1.0), ki=(1.0, 1.0, 1.0))
    rc.set_output_limit(0.2)
    # WHEN the error persists / THEN torque clamped and no integration behind the clamp
    for _ in range(200):
        t = rc.update((0.0, 0.0, 0.0), (1.0, -1.0, 1.0), DT)
    assert t == pytest.approx((0.2, -0.2, 0.2), abs=EXACT)
    assert rc.integrator == (0.0, 0.0, 0.0)


def test_mixer_saturation_blocks_integration_per_axis_and_direction():
    # GIVEN roll saturated positive, pitch saturated negative, yaw free
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(1.0, 1.0, 1.0))
    sat = (1, -1, 0)
    # WHEN all errors push into the saturation (roll +, pitch -) and yaw +
    for _ in range(100):
        rc.update((0.0, 0.0, 0.0), (0.5, -0.5, 0.5), DT, saturation=sat)
    ix, iy, iz = rc.integrator
    # THEN roll and pitch did not integrate, yaw did
    assert ix == 0.0
    assert iy == 0.0
    i_factor = 1.0 - (0.5 / math.radians(400.0)) ** 2  # PX4's large-error fade
    assert iz == pytest.approx(100 * i_factor * 0.5 * DT, rel=1e-9)
    # WHEN the errors reverse (out of saturation) / THEN they may unwind
    rc.update((0.0, 0.0, 0.0), (-0.5, 0.5, 0.0), DT, saturation=sat)
    ix, iy, _ = rc.integrator
    assert ix < 0.0 < iy


def test_landed_holds_integrators():
    # GIVEN some integrator
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(1.0, 1.0, 1.0))
    for _ in range(100):
        rc.update((0.0, 0.0, 0.0), (0.5, 0.5, 0.5), DT)
    held = rc.integrator
    # WHEN landed with an error / THEN the integrators do not change (PX4: no integration)
    for _ in range(1000):
        rc.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), DT, landed=True)
    assert rc.integrator == held
    # AND reset_integral zeroes them
    rc.reset_integral()
    assert rc.integrator == (0.0, 0.0, 0.0)


def test_large_error_fades_integral_gain():
    # GIVEN ki = 1 / WHEN the rate error exceeds 400 deg/s / THEN no integration (PX4 i_factor)
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(1.0, 1.0, 1.0))
    rc.set_integrator_limits((10.0, 10.0, 10.0))
    big = math.radians(450.0)
    rc.update((0.0, 0.0, 0.0), (big, 0.0, 0.0), DT)
    assert rc.integrator[0] == 0.0
    # AND at half that rate the gain is 1 - 0.5^2 = 0.75
    half = math.radians(200.0)
    rc.update((0.0, 0.0, 0.0), (half, 0.0, 0.0), DT)
    assert rc.integrator[0] == pytest.approx(0.75 * half * DT, rel=1e-9)


def test_derivative_on_measurement_no_spike_first_call():
    # GIVEN kd only and a non-zero rate on the first call
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0), kd=(0.01, 0.01, 0.01))
    # WHEN first called / THEN no derivative spike
    assert rc.update((1.0, -1.0, 0.5), (0.0, 0.0, 0.0), DT) == (0.0, 0.0, 0.0)
    # WHEN the roll rate then rises by 0.001 per ms (1 rad/s^2) / THEN D = -kd * 1
    t = rc.update((1.001, -1.0, 0.5), (0.0, 0.0, 0.0), DT)
    assert t == pytest.approx((-0.01, 0.0, 0.0), abs=1e-9)
    # AND a setpoint step produces no D term (no kick)
    t = rc.update((1.001, -1.0, 0.5), (5.0, 5.0, 5.0), DT)
    assert t == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_supplied_angular_accel_used():
    # GIVEN kd and a supplied angular acceleration / THEN D = -kd * accel, even on the first call
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0), kd=(0.1, 0.2, 0.3))
    t = rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT, angular_accel=(1.0, 1.0, -1.0))
    assert t == pytest.approx((-0.1, -0.2, 0.3), abs=EXACT)


def test_d_cutoff_smooths_differentiated_gyro():
    # GIVEN gyro noise alternating +-0.001 rad/s each sample
    raw = _controller(kp=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0), kd=(0.01, 0.0, 0.0))
    filt = _controller(kp=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0), kd=(0.01, 0.0, 0.0))
    filt.set_d_cutoff(20.0)
    pr = pf = 0.0
    for k in range(400):
        r = (0.001 if k % 2 else -0.001, 0.0, 0.0)
        a = raw.update(r, (0.0, 0.0, 0.0), DT)[0]
        b = filt.update(r, (0.0, 0.0, 0.0), DT)[0]
        if k > 100:
            pr, pf = max(pr, abs(a)), max(pf, abs(b))
    # WHEN / THEN the 20 Hz filter attenuates the 500 Hz noise at least 10x
    assert pr == pytest.approx(0.01 * 0.002 / DT, rel=1e-9)
    assert pf < pr / 10.0


def test_nan_gyro_axis_outputs_zero_and_keeps_state():
    # GIVEN a running controller with integrators
    rc = _controller(kp=(1.0, 1.0, 1.0), ki=(1.0, 1.0, 1.0))
    for _ in range(10):
        rc.update((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), DT)
    before = rc.integrator
    # WHEN the pitch gyro is NaN / THEN pitch torque 0, its integrator untouched; others run
    t = rc.update((0.0, NAN, 0.0), (0.1, 0.1, 0.1), DT)
    assert t[1] == 0.0
    assert all(math.isfinite(v) for v in t)
    assert rc.integrator[1] == before[1]
    assert rc.integrator[0] > before[0]


@pytest.mark.parametrize("dt", [0.0, -1.0, math.nan])
def test_invalid_dt_returns_previous_torque(dt):
    rc = _controller()
    last = rc.update((0.0, 0.0, 0.0), (0.2, 0.2, 0.2), DT)
    assert rc.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), dt) == last


def test_new_d_cutoff_applies_on_the_next_step():
    # GIVEN kd only, running at a fixed dt with a 40 Hz D low-pass (its factor is kept between calls)
    rc = _controller(kp=(0.0, 0.0, 0.0), ki=(0.0, 0.0, 0.0), kd=(1.0, 0.0, 0.0))
    rc.set_d_cutoff(40.0)
    for k in range(5):
        rc.update((0.001 * k, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    # WHEN the cutoff changes and the history is cleared, then the roll rate steps by 0.002
    rc.set_d_cutoff(5.0)
    rc.reset_integral()
    rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    t = rc.update((0.002, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    # THEN D uses the 5 Hz factor: -kd * (1 - exp(-2 pi 5 dt)) * step / dt
    assert t[0] == -((1.0 - math.exp(-2.0 * math.pi * 5.0 * DT)) * (0.002 * (1.0 / DT)))
    # AND a different dt gets its own factor
    t = rc.update((0.004, 0.0, 0.0), (0.0, 0.0, 0.0), 2 * DT)
    a = 1.0 - math.exp(-2.0 * math.pi * 5.0 * 2 * DT)
    d_prev = -t[0]  # recomputed below from the previous filtered value
    prev = (1.0 - math.exp(-2.0 * math.pi * 5.0 * DT)) * (0.002 * (1.0 / DT))
    assert d_prev == prev + a * ((0.004 - 0.002) * (1.0 / (2 * DT)) - prev)
