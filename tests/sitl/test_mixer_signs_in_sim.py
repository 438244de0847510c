"""The mixer's sign convention checked on the simulated vehicle: a positive roll command rolls
right (FRD +x), positive pitch pitches the nose up, positive yaw turns the nose right."""

import pytest

from mavfc.lib.mixer import Mixer
from sim.sitl import Simulator, SimulatorConfig


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_positive_torque_command_gives_positive_body_rate(axis):
    sim = Simulator(SimulatorConfig(sensor_noise=False, integrator="rk4"))
    sim.reset((0.0, 0.0, -10.0), rotor_speed_rad_s=sim.params.hover_omega_rad_s)
    mixer = Mixer(idle_norm=0.05)
    torque = [0.0, 0.0, 0.0]
    torque[axis] = 0.05
    motors, _, _ = mixer.mix(tuple(torque), sim.params.hover_thrust_norm, True)
    sim.set_motors(motors, True)
    sim.step_to(200_000)  # 0.2 s
    rates = sim.state.rates_frd
    assert rates[axis] > 0.02  # yaw authority is low on this airframe (about 1.5 rad/s^2)
    for other in {0, 1, 2} - {axis}:
        assert abs(rates[other]) < 0.2 * rates[axis]
