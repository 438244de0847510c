"""pwm_out writes the HAL in output order (CA_ROTOR*) through THR_MDL_FAC; the defaults are the
paper's order unchanged, a geometry the X mix cannot fly keeps the previous stage, and disarmed
commands are never remapped."""

from __future__ import annotations

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.pwm_out import PwmOutModule
from mavfc.msgs import ActuatorMotors, NavState, VehicleStatus

PX4_QUAD_X = {"CA_ROTOR0_PX": 0.15, "CA_ROTOR0_PY": 0.25, "CA_ROTOR0_KM": 0.05,
              "CA_ROTOR1_PX": -0.15, "CA_ROTOR1_PY": -0.19, "CA_ROTOR1_KM": 0.05,
              "CA_ROTOR2_PX": 0.15, "CA_ROTOR2_PY": -0.19, "CA_ROTOR2_KM": -0.05,
              "CA_ROTOR3_PX": -0.15, "CA_ROTOR3_PY": 0.19, "CA_ROTOR3_KM": -0.05}


class Motors:
    def __init__(self) -> None:
        self.writes: list = []

    def write(self, control, armed) -> None:
        self.writes.append((tuple(control), armed))


def _out(values: dict[str, float] | None = None):
    motors = Motors()
    ap = Autopilot(Hal(motors=motors), LockstepClock(), [PwmOutModule],
                   param_overrides={"IMU_RATE_HZ": 250, **(values or {})})
    ap.tick()
    return ap, ap.module("pwm_out"), motors


def _send(ap, motors: tuple[float, float, float, float], armed: bool = True):  # type: ignore[no-untyped-def]
    ap.clock.advance_us(4000)
    now = ap.clock.now_us()
    ap.bus.publication("vehicle_status").publish(VehicleStatus(now, now, armed, NavState.POSCTL))
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(now, now, motors, armed))
    ap.tick()


def test_defaults_write_the_mixer_order_unchanged() -> None:
    ap, _, motors = _out()
    _send(ap, (0.1, 0.2, 0.3, 0.4))
    assert motors.writes[-1] == ((0.1, 0.2, 0.3, 0.4), True)


def test_px4_order_and_thrust_curve() -> None:
    ap, _, motors = _out({**PX4_QUAD_X, "THR_MDL_FAC": 1.0})
    fl, fr, br, bl = 0.16, 0.25, 0.36, 0.49
    _send(ap, (fl, fr, br, bl))
    assert motors.writes[-1][0] == pytest.approx((fr ** 0.5, bl ** 0.5, fl ** 0.5, br ** 0.5))  # 0 FR 1 BL 2 FL 3 BR
    _send(ap, (0.0, 0.0, 0.0, 0.0), armed=False)
    assert motors.writes[-1] == ((0.0, 0.0, 0.0, 0.0), False)


def test_bad_geometry_keeps_the_previous_stage() -> None:
    ap, m, motors = _out(PX4_QUAD_X)
    assert ap.params.set("CA_ROTOR0_KM", -0.05).ok  # FR spinning CW: the X mix cannot fly it
    ap.tick()
    assert "spins" in m.geometry_error
    _send(ap, (0.1, 0.2, 0.3, 0.4))
    assert motors.writes[-1][0] == pytest.approx((0.2, 0.4, 0.1, 0.3))  # still PX4's order
