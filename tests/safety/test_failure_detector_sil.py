"""The attitude failure detector in SIL, driven over MAVLink: a motor cut with MAV_CMD_INJECT_FAILURE
(as MAVSDK's Failure plugin does against PX4 SITL) flips the quadcopter, and the commander stops the
motors as PX4 does: lockdown right after takeoff, termination later, only the text with the
circuit breaker set. (The simulator's ground levels a landed vehicle, so the pre-arm refusal of a
vehicle on its back is tested with the commander alone, tests/modules.)

The flip has to be seen in the air, before the ground rocks the airframe level again (with a
rotation the gyro reads, so the estimate levels too): the vehicle takes off to 4 m, and the
detector trips at 30 deg held 0.1 s (the thresholds are parameters; what is tested is the
commander's verdict). From PX4's 2.5 m with 60 deg held 0.3 s, the motor cut reaches the ground
at 69 deg of roll, 0.07 s after crossing 60 deg."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from sil_link import LinkedSil

from mavfc.mavlink_dialect import mavlink as M

MOTOR, OFF, OK = M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, M.FAILURE_TYPE_OK
FLIP = {"FD_FAIL_R": 30, "FD_FAIL_P": 30, "FD_FAIL_R_TTRI": 0.1, "FD_FAIL_P_TTRI": 0.1, "MIS_TAKEOFF_ALT": 4.0,
        "MPC_TKO_SPEED": 3.0}


@pytest.fixture
def vehicle() -> Iterator[object]:
    made: list[LinkedSil] = []

    def make(params: dict[str, float] | None = None) -> LinkedSil:
        v = LinkedSil({"SYS_FAILURE_EN": 1, **FLIP, **(params or {})})
        made.append(v)
        return v

    yield make
    for v in made:
        v.close()


def _cut_motor(v: LinkedSil) -> None:
    assert v.command(M.MAV_CMD_INJECT_FAILURE, MOTOR, OFF, 1).result == M.MAV_RESULT_ACCEPTED


def test_a_flip_in_flight_terminates(vehicle) -> None:  # type: ignore[no-untyped-def]
    v = vehicle()
    v.take_off()  # 4 s of hover: past COM_LKDOWN_TKO
    _cut_motor(v)
    v.run(1.5)
    said = v.said()
    assert any(f"Critical failure detected ({axis}): terminate" in said for axis in ("roll", "pitch"))
    assert not v.armed and max(v.sil.sim.motor_command) == 0.0


def test_a_flip_right_after_takeoff_is_a_lockdown(vehicle) -> None:  # type: ignore[no-untyped-def]
    v = vehicle({"COM_LKDOWN_TKO": 5.0})
    v.take_off(hover_s=2.5)
    _cut_motor(v)
    v.run(1.5)
    assert "): lockdown" in v.said()
    assert not v.armed and max(v.sil.sim.motor_command) == 0.0


def test_with_the_circuit_breaker_set_it_only_says_so(vehicle) -> None:  # type: ignore[no-untyped-def]
    v = vehicle({"CBRK_FLIGHTTERM": 121212, "COM_LKDOWN_TKO": 0.0})
    v.take_off()
    _cut_motor(v)
    v.run(1.5)
    said = v.said()
    assert "Critical failure detected (" in said and "terminate" not in said and "lockdown" not in said
    assert v.armed  # PX4 with CBRK_FLIGHTTERM: nothing stops the motors


def test_a_normal_flight_never_trips_it(vehicle) -> None:  # type: ignore[no-untyped-def]
    v = vehicle()
    v.take_off()
    v.run(3.0)
    assert "Critical failure" not in v.said() and v.armed
