"""The mixer module writes the HAL in output order (CA_ROTOR*) through THR_MDL_FAC; the defaults are the
paper's order unchanged, and a geometry the X mix cannot fly keeps the previous map."""

from __future__ import annotations

import pytest

from mavfc.bus import Bus
from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.modules.base import ModuleContext
from mavfc.modules.mixer import MixerModule
from mavfc.msgs import ActuatorControls, VehicleControlMode
from mavfc.params import ParamRegistry

PX4_QUAD_X = {"CA_ROTOR0_PX": 0.15, "CA_ROTOR0_PY": 0.25, "CA_ROTOR0_KM": 0.05,
              "CA_ROTOR1_PX": -0.15, "CA_ROTOR1_PY": -0.19, "CA_ROTOR1_KM": 0.05,
              "CA_ROTOR2_PX": 0.15, "CA_ROTOR2_PY": -0.19, "CA_ROTOR2_KM": -0.05,
              "CA_ROTOR3_PX": -0.15, "CA_ROTOR3_PY": 0.19, "CA_ROTOR3_KM": -0.05}


class Motors:
    def __init__(self) -> None:
        self.writes: list = []

    def write(self, control, armed) -> None:
        self.writes.append((tuple(control), armed))


def _mixer(values: dict[str, float] | None = None):
    bus, reg, motors = Bus(), ParamRegistry(), Motors()
    reg.declare(MixerModule.PARAMS)
    m = MixerModule(ModuleContext(bus, reg, LockstepClock(), Hal(motors=motors)))
    if values:
        assert all(r.ok for r in reg.set_many(values))
    m.on_params()
    bus.publication("vehicle_control_mode").publish(VehicleControlMode(0, 0, True, True, True, False, False))
    return m, bus, motors


def _mix(m, bus, torque, thrust):
    bus.publication("actuator_controls").publish(ActuatorControls(0, 0, torque, thrust))
    m.run()
    return bus.latest("actuator_motors").control


def test_defaults_write_the_mixer_order_unchanged() -> None:
    m, bus, motors = _mixer()
    mixed = _mix(m, bus, (0.05, -0.02, 0.01), 0.5)
    assert motors.writes[-1] == (tuple(mixed), True)


def test_px4_order_and_thrust_curve() -> None:
    m, bus, motors = _mixer({**PX4_QUAD_X, "THR_MDL_FAC": 1.0})
    mixed = _mix(m, bus, (0.1, 0.0, 0.0), 0.36)  # +roll: the left motors (FL, BL) up
    out = motors.writes[-1][0]
    fl, fr, br, bl = mixed
    assert out == pytest.approx((fr ** 0.5, bl ** 0.5, fl ** 0.5, br ** 0.5))  # PX4: 0 FR, 1 BL, 2 FL, 3 BR
    assert out[2] > out[0] and out[1] > out[3]


def test_bad_geometry_keeps_the_previous_map() -> None:
    m, bus, motors = _mixer(PX4_QUAD_X)
    m.params.set_many({"CA_ROTOR0_KM": -0.05})  # FR spinning CW: the X mix cannot fly it
    m.on_params()
    assert "spins" in m.geometry_error
    mixed = _mix(m, bus, (0.1, 0.0, 0.0), 0.5)
    assert motors.writes[-1][0][2] == pytest.approx(mixed[0])  # still PX4's order
