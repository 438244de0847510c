"""The autopilot's side of the protocol on a scripted transport: the handshake PX4 sends, the
HIL_SENSOR groups PX4 requires, units, the lockstep clock and its reply, and a restarted simulator
whose time goes back (the clock stays monotonic). No sockets, no processes."""

from __future__ import annotations

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.hil import HilInterface
from mavfc.hal.hil_link import Transport, parse_endpoint
from mavfc.mavlink_dialect import mavlink as M


class Script(Transport):
    def __init__(self) -> None:
        self.connected = False
        self.drops = 0
        self.inbox: list[bytes] = []
        self.sent: list = []
        self._parser = M.MAVLink(None, 0, 0)
        self._mav = M.MAVLink(None, 1, 51)

    def poll_connect(self) -> bool:
        self.connected = True
        return True

    def push(self, *msgs) -> None:  # type: ignore[no-untyped-def]
        for m in msgs:
            self.inbox.append(m.pack(self._mav))

    def recv(self, timeout_s: float) -> bytes | None:
        if not self.connected:
            return None
        data, self.inbox = b"".join(self.inbox), []
        return data

    def send(self, data: bytes) -> bool:
        self.sent += [m for m in self._parser.parse_buffer(data) or []]
        return True

    def close(self) -> None:
        self.connected = False


def sensor(t: int, fields: int = 0x1FFF, zacc: float = -9.81):  # type: ignore[no-untyped-def]
    return M.MAVLink_hil_sensor_message(t, 0.0, 0.0, zacc, 0.01, 0.0, 0.0, 0.2, 0.0, 0.4, 955.0, 0.0, 488.0, 20.0,
                                        fields, 0)


def test_endpoints() -> None:
    assert parse_endpoint("tcp:127.0.0.1:4560").port == 4560
    assert parse_endpoint("udp:0.0.0.0:14560").kind == "udp"
    s = parse_endpoint("serial:/dev/ttyACM0:921600")
    assert (s.device, s.baud) == ("/dev/ttyACM0", 921600)
    for bad in ("tcp:4560", "serial:/dev/ttyACM0", "http:x:1", "udp:host:99999"):
        with pytest.raises(ValueError):
            parse_endpoint(bad)


def test_handshake_groups_units_clock_and_reply() -> None:
    tr, clock = Script(), LockstepClock()
    hil = HilInterface(tr, clock, out=open("/dev/null", "w"))  # noqa: SIM115
    hal = hil.hal()
    assert hal.truth is None  # ground truth is never offered to the controllers
    tr.push(sensor(10_000))
    assert hil.service(0.0)
    kinds = [m.get_type() for m in tr.sent]
    assert kinds[:2] == ["HEARTBEAT", "COMMAND_LONG"]  # PX4's order: heartbeat first, then the interval
    hb, ci = tr.sent[0], tr.sent[1]
    assert hb.autopilot == M.MAV_AUTOPILOT_PX4 and not hb.base_mode & 128
    assert ci.command == M.MAV_CMD_SET_MESSAGE_INTERVAL and ci.param1 == 115 and ci.param2 == 20_000
    assert hil.next_sensor() == 10_000 and clock.now_us() == 10_000
    imu, mag, baro = hal.imu.read(), hal.mag.read(), hal.baro.read()
    assert imu.accel_frd_m_s2 == (0.0, 0.0, pytest.approx(-9.81)) and imu.timestamp_sample_us == 10_000
    assert mag.field_frd_gauss == (pytest.approx(0.2), 0.0, pytest.approx(0.4))
    assert baro.pressure_pa == pytest.approx(95500.0)  # hPa -> Pa
    hal.motors.write((0.6, 0.6, 0.6, 0.6), True)
    hil.reply()
    hb2, act = tr.sent[-2], tr.sent[-1]
    assert hb2.get_type() == "HEARTBEAT" and hb2.base_mode & 128  # the arm is announced before the reply
    assert act.get_type() == "HIL_ACTUATOR_CONTROLS" and act.time_usec == 10_000
    assert act.mode & 128 and act.flags == 1 and list(act.controls[:4]) == pytest.approx([0.6] * 4)

    # a partial group is not a sample (PX4 needs every bit of a group): gyro only, mag without z
    tr.push(sensor(14_000, fields=0x0038 | 0x0040))
    hil.service(0.0)
    assert hil.next_sensor() == 14_000
    assert hal.imu.read() is None and hal.mag.read() is None and hal.baro.read() is None

    # GPS units: degE7, mm, cm/s, eph/epv cm; it belongs to the step of the HIL_SENSOR after it
    tr.push(M.MAVLink_hil_gps_message(0, 3, 473977420, 85455940, 488500, 120, 250, 100, 100, -50, 10, 0, 11, 0, 0),
            sensor(18_000))
    hil.service(0.0)
    hil.next_sensor()
    g = hal.gps.read()
    assert g.timestamp_sample_us == 18_000 and g.lat_deg == pytest.approx(47.397742) and g.alt_amsl_m == 488.5
    assert g.vel_ned_m_s == pytest.approx((1.0, -0.5, 0.1)) and g.eph_m == 1.2 and g.epv_m == 2.5
    assert g.fix_type == 3 and g.satellites == 11


def test_disarmed_sends_zeros_and_restarted_simulator_keeps_the_clock_monotonic() -> None:
    tr, clock = Script(), LockstepClock()
    hil = HilInterface(tr, clock, out=open("/dev/null", "w"))  # noqa: SIM115
    tr.push(sensor(5_000_000))
    hil.service(0.0)
    hil.next_sensor()
    hil.hal().motors.write((0.7, 0.7, 0.7, 0.7), False)
    hil.reply()
    act = tr.sent[-1]
    assert list(act.controls) == [0.0] * 16 and not act.mode & 128
    tr.connected = False  # the simulator went away ...
    assert not hil.service(0.0)
    tr.push(sensor(4_000))  # ... and a new one starts from zero
    hil.service(0.0)
    t = hil.next_sensor()
    assert t > 5_000_000 and clock.now_us() == t
    hil.reply()
    assert tr.sent[-1].time_usec == 4_000  # the reply carries the simulator's own time
    assert hil.reconnects == 1


def test_non_finite_sensor_values_never_reach_the_hal() -> None:
    tr, clock = Script(), LockstepClock()
    hil = HilInterface(tr, clock, out=open("/dev/null", "w"))  # noqa: SIM115
    hal = hil.hal()
    tr.push(sensor(4_000, zacc=float("nan")),
            M.MAVLink_hil_gps_message(0, 3, 2_000_000_000, 0, 0, 100, 100, 0, 0, 0, 0, 0, 10, 0, 0), sensor(8_000))
    hil.service(0.0)
    assert hil.next_sensor() == 4_000
    assert hal.imu.read() is None and hal.mag.read() is not None  # only the broken group is dropped
    assert hil.next_sensor() == 8_000
    assert hal.gps.read() is None and hal.imu.read() is not None  # latitude 200 deg: refused
    assert hil.rejected == 2
