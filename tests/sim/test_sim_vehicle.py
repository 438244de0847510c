"""Vehicle file: the paper's numbers, the derived limits (perf-anchors V2) and the mixer order."""

from __future__ import annotations

import copy
import math

import pytest

from sim.vehicle import VEHICLES_DIR, load_vehicle, params_from_dict, tomllib


def test_ardrone_numbers_follow_the_paper() -> None:
    p = load_vehicle("ardrone")
    assert p.mass_kg == 1.5
    assert p.ixx_kg_m2 == p.iyy_kg_m2 == 0.0458929  # the paper, not the xacro's 0.0347563
    assert p.izz_kg_m2 == 0.0977
    assert p.motor_constant == 8.54858e-6 and p.moment_constant_m == 0.016
    assert (p.time_constant_up_s, p.time_constant_down_s) == (0.0125, 0.025)
    assert p.omega_max_rad_s == 838.0 and p.rotor_drag_coefficient == 8.06428e-5
    assert p.gravity_m_s2 == 9.80665


def test_derived_limits_match_perf_anchor_v2() -> None:
    p = load_vehicle()
    assert p.t_max_n == pytest.approx(6.00, abs=0.01)
    assert p.thrust_to_weight == pytest.approx(1.63, abs=0.01)
    assert p.hover_omega_rad_s == pytest.approx(656, abs=1)
    assert p.hover_thrust_norm * 4 * p.t_max_n == pytest.approx(p.weight_n, rel=1e-12)
    assert p.max_roll_accel_rad_s2 == pytest.approx(25.8, abs=0.1)
    assert p.max_yaw_accel_rad_s2 == pytest.approx(1.5, abs=0.05)


def test_motor_order_and_spin_directions_match_the_mixer() -> None:
    p = load_vehicle()
    # clockwise from front-left seen from above: FL(+x,-y), FR(+x,+y), BR(-x,+y), BL(-x,-y)
    quadrants = [(math.copysign(1, x), math.copysign(1, y))
                 for x, y in zip(p.motor_x_m, p.motor_y_m, strict=True)]
    assert quadrants == [(1, -1), (1, 1), (-1, 1), (-1, -1)]
    assert all(abs(v) == 0.127 for v in p.motor_x_m + p.motor_y_m)
    # FL and BR spin CW (reaction -z, yaw left), FR and BL CCW (reaction +z)
    assert p.motor_yaw_sign == (-1.0, 1.0, -1.0, 1.0)


def test_a_swapped_motor_is_rejected() -> None:
    with (VEHICLES_DIR / "ardrone.toml").open("rb") as f:
        d = tomllib.load(f)
    bad = copy.deepcopy(d)
    bad["motor"][0], bad["motor"][1] = bad["motor"][1], bad["motor"][0]
    with pytest.raises(ValueError, match="mixer order"):
        params_from_dict(bad)
    bad = copy.deepcopy(d)
    bad["motor"][2]["direction"] = "sideways"
    with pytest.raises(ValueError, match="direction"):
        params_from_dict(bad)


def test_battery_curve_interpolates() -> None:
    b = load_vehicle().battery
    assert b.open_circuit_voltage(1.0) == pytest.approx(16.8)
    assert b.open_circuit_voltage(0.0) == pytest.approx(13.2)
    assert b.open_circuit_voltage(0.45) == pytest.approx(4 * 3.82)
    assert b.open_circuit_voltage(-1.0) == pytest.approx(13.2)
