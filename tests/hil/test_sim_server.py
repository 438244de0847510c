"""``mavfc-sim`` judged by a client that acts as PX4 does: connect, HEARTBEAT, SET_MESSAGE_INTERVAL,
lockstep replies; the accelerometer at rest, full throttle climbing, HIL_GPS rate and units."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavfc.mavlink_dialect import mavlink as M
from tests.hil.harness import Px4Client, free_port, start_sim, stop

pytestmark = pytest.mark.e2e
RATE = 250
PERIOD = 1_000_000 // RATE


@pytest.fixture
def client(tmp_path: Path) -> Iterator[Px4Client]:
    port = free_port()
    proc = start_sim("--port", str(port), "--speed", "max", "--seed", "1", log=tmp_path / "sim.log")
    c = Px4Client(port)
    try:
        yield c
    finally:
        c.close()
        stop(proc)


def _lockstep(c: Px4Client, steps: int, controls, armed: bool, seen: list) -> list:  # type: ignore[no-untyped-def]
    """Reply once to each HIL_SENSOR; return the sensors."""
    sensors = []
    while len(sensors) < steps:
        m = c.until("HIL_SENSOR", seen=seen)
        sensors.append(m)
        c.actuators(m.time_usec, controls, armed)
    return sensors


def test_handshake_units_and_lockstep(client: Px4Client) -> None:
    c = client
    c.heartbeat(False)
    c.request_truth(5000)
    seen: list = []
    hb = c.until("HEARTBEAT", seen=seen)
    assert hb.type == M.MAV_TYPE_QUADROTOR
    ack = c.until("COMMAND_ACK", seen=seen)
    assert ack.command == M.MAV_CMD_SET_MESSAGE_INTERVAL and ack.result == M.MAV_RESULT_ACCEPTED
    sensors = _lockstep(c, 500, [0.0] * 4, False, seen)  # 2 s at rest, disarmed

    t = [s.time_usec for s in sensors]
    assert all(b - a == PERIOD for a, b in zip(t, t[1:])), "one step of 1/rate per actuator reply"
    s = sensors[-1]
    assert s.fields_updated & 0x3F == 0x3F  # accel + gyro every step
    assert abs(s.zacc + 9.81) < 0.3 and abs(s.xacc) < 0.3 and abs(s.yacc) < 0.3  # specific force, FRD
    assert all(abs(g) < 0.02 for g in (s.xgyro, s.ygyro, s.zgyro))
    mags = [x for x in sensors if x.fields_updated & 0x1C0 == 0x1C0]
    baros = [x for x in sensors if x.fields_updated & 0x1A00 == 0x1A00]
    assert 90 <= len(mags) <= 110 and 90 <= len(baros) <= 110  # 50 Hz each, flagged only when fresh
    m = mags[-1]
    assert 0.4 < math.sqrt(m.xmag ** 2 + m.ymag ** 2 + m.zmag ** 2) < 0.56  # gauss (Zurich ~0.48)
    b = baros[-1]
    assert 940 < b.abs_pressure < 970 and abs(b.pressure_alt - 488) < 5  # hPa at 488 m AMSL

    gps = [x for x in seen if x.get_type() == "HIL_GPS"]
    assert 18 <= len(gps) <= 21  # 10 Hz over 2 s (the first after the 0.12 s latency)
    g = gps[-1]
    assert abs(g.lat - 473977420) < 50 and abs(g.lon - 85455940) < 50  # degE7, within ~0.5 m
    assert abs(g.alt - 488000) < 500  # mm MSL
    assert g.fix_type == 3 and g.satellites_visible == 12 and g.eph == 100 and g.epv == 100  # cm
    assert abs(g.vn) < 20 and abs(g.ve) < 20 and abs(g.vd) < 20  # cm/s
    truth = [x for x in seen if x.get_type() == "HIL_STATE_QUATERNION"]
    assert len(truth) >= 240  # asked for 200 Hz: every step that 5 ms has passed (125 Hz on a 4 ms grid)
    assert abs(truth[-1].attitude_quaternion[0] - 1.0) < 1e-6 and abs(truth[-1].zacc + 1000) < 5  # mG

    # lockstep: no reply, no step
    c.until("HIL_SENSOR", seen=seen)
    time.sleep(0.3)
    extra = []
    while (m := c.recv(0.05)) is not None:
        extra.append(m)
    assert not [x for x in extra if x.get_type() == "HIL_SENSOR"], "the simulator stepped without a reply"


def test_full_throttle_climbs_only_when_armed(client: Px4Client) -> None:
    c = client
    c.heartbeat(False)
    c.request_truth(PERIOD)
    seen: list = []
    _lockstep(c, 125, [1.0] * 4, False, seen)  # disarmed: full controls do nothing
    truth = [x for x in seen if x.get_type() == "HIL_STATE_QUATERNION"]
    assert truth[-1].alt == pytest.approx(488000, abs=1)
    c.heartbeat(True)
    _lockstep(c, 250, [1.0] * 4, True, seen)  # 1 s at full throttle
    truth = [x for x in seen if x.get_type() == "HIL_STATE_QUATERNION"]
    climb = (truth[-1].alt - 488000) / 1000.0
    assert climb > 2.0, climb  # T/W = 2.3: ~6 m in 1 s less the spin-up
    assert truth[-1].vz < -300  # cm/s, NED: going up
    c.heartbeat(False)  # the autopilot's heartbeat says disarmed: motors stop whatever the controls say
    _lockstep(c, 2, [1.0] * 4, True, seen)
    s = _lockstep(c, 50, [1.0] * 4, True, seen)
    assert s[-1].zacc > -3.0  # thrust gone: the accelerometer falls towards free fall (0)


def test_speed_factor_from_the_environment() -> None:
    from sim.hil.cli import resolve_speed

    assert resolve_speed(None, {}) == 1.0
    assert resolve_speed(None, {"PX4_SIM_SPEED_FACTOR": "5"}) == 5.0
    assert resolve_speed(None, {"PX4_SIM_SPEED_FACTOR": "max"}) == math.inf
    assert resolve_speed(2.0, {"PX4_SIM_SPEED_FACTOR": "5"}) == 2.0  # --speed wins
    with pytest.raises(ValueError):
        resolve_speed(None, {"PX4_SIM_SPEED_FACTOR": "fast"})


def test_no_lockstep_free_runs_at_the_speed_factor(tmp_path: Path) -> None:
    port = free_port()
    proc = start_sim("--port", str(port), "--speed", "2", "--no-lockstep", log=tmp_path / "sim.log")
    c = Px4Client(port)
    try:
        c.heartbeat(False)
        first = c.until("HIL_SENSOR")
        c.actuators(first.time_usec, [0.0] * 4, False)  # one reply, then silence: it must keep going
        t0 = time.monotonic()
        last = first
        while time.monotonic() - t0 < 1.0:
            m = c.recv(0.5)
            if m is not None and m.get_type() == "HIL_SENSOR":
                last = m
        sim_s = (last.time_usec - first.time_usec) / 1e6
        # it keeps stepping with no replies (lockstep would stop after one), and never faster than
        # --speed 2 allows; the lower bound is loose because a loaded machine may run it slower
        assert 0.3 < sim_s < 2.3, sim_s
    finally:
        c.close()
        stop(proc)


def test_bad_input_changes_nothing(client: Px4Client) -> None:
    """Garbage bytes, a NaN interval and NaN controls: refused or ignored, and the simulator steps on."""
    c = client
    c.heartbeat(True)
    c.sock.sendall(b"\xfd\x09garbage" * 20)
    c.send(M.MAVLink_command_long_message(0, 0, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, float("nan"), float("nan"),
                                          0, 0, 0, 0, 0))
    seen: list = []
    ack = c.until("COMMAND_ACK", seen=seen)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    sensors = _lockstep(c, 50, [float("nan")] * 4, True, seen)
    assert abs(sensors[-1].zacc + 9.81) < 0.3  # NaN controls are 0: still resting on the ground
    assert not [m for m in seen if m.get_type() == "HIL_STATE_QUATERNION"]  # no truth was switched on


def test_wind_pushes_the_vehicle_downwind(tmp_path: Path) -> None:
    port = free_port()
    proc = start_sim("--port", str(port), "--speed", "max", "--wind", "5,0,0", log=tmp_path / "sim.log")
    c = Px4Client(port)
    try:
        c.heartbeat(True)
        c.request_truth(PERIOD)
        seen: list = []
        _lockstep(c, 500, [0.7] * 4, True, seen)  # 2 s of a gentle climb, no attitude control
        truth = [m for m in seen if m.get_type() == "HIL_STATE_QUATERNION"]
        assert truth[-1].alt > 488500  # airborne
        assert truth[-1].vx > 30  # cm/s north: blown downwind by the 5 m/s northward air
        assert abs(truth[-1].vy) < 0.3 * truth[-1].vx
    finally:
        c.close()
        stop(proc)
