"""Indoor flight without GPS: ``mavfc sil`` (in process, lockstep, as fast as the CPU allows) with
the GPS failed off from boot by MAV_CMD_INJECT_FAILURE, and a pymavlink "motion capture" client
sending VISION_POSITION_ESTIMATE at 40 Hz computed from the simulator's truth plus noise. The
vehicle arms, takes off and holds its position on vision alone (the ESKF, EKF2_EV_CTRL default:
horizontal + vertical position + yaw); garbage from the mocap mid-flight is dropped, not flown."""

from __future__ import annotations

import math
import random
import socket
import struct
from pathlib import Path
from typing import Any

import pytest

from mavfc.frames import local_ned_to_global
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.config import UdpLinkSpec
from sim.sil_server import SilServer

MOCAP_PERIOD_US = 25_000  # 40 Hz
POS_SIGMA_M = 0.005
YAW_SIGMA_RAD = 0.005
HOLD_S = 20.0
# measured (seed 5) 0.013-0.020 m horizontal, 0.014-0.024 m vertical: the runs differ, the mocap's
# datagrams reach the vehicle's socket on the wall clock, not in lockstep; README states the bound
HOLD_BOUND_XY_M = 0.05
HOLD_BOUND_Z_M = 0.05


class Mocap:
    """A pymavlink client on the vehicle's UDP port: the mocap and a minimal GCS in one."""

    def __init__(self, server: SilServer, seed: int = 1) -> None:
        self.server = server
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", server.mav.links[0].local_port)
        self.mav = M.MAVLink(None, 255, 190)
        self.parser = M.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        self.rng = random.Random(seed)
        self.next_us = 0
        self.fixes_sent = 0
        self.acks: dict[int, int] = {}
        self.sys_status: Any = None
        self.home_seen = False
        self.last: dict[str, Any] = {}  # the last message of each type

    def send(self, msg: Any) -> None:
        self.sock.sendto(msg.pack(self.mav), self.addr)

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(M.MAVLink_command_long_message(1, 1, cmd, 0, *p))

    def set_int_param(self, name: str, value: int) -> None:
        as_float = struct.unpack("<f", struct.pack("<i", value))[0]  # PX4's bytewise encoding
        self.send(M.MAVLink_param_set_message(1, 1, name.encode(), as_float, M.MAV_PARAM_TYPE_INT32))

    def step(self, n: int = 1) -> None:
        """Advance the vehicle ``n`` ticks, sending a mocap fix whenever one is due."""
        for _ in range(n):
            t = self.server.clock.now_us()
            if t >= self.next_us:
                self.next_us = max(self.next_us + MOCAP_PERIOD_US, t)  # 40 Hz on average, on the tick grid
                tr = self.server.sim.truth()
                q = tr.q_wxyz
                yaw = math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] ** 2 + q[3] ** 2))
                g = self.rng.gauss
                x, y, z = (c + POS_SIGMA_M * g(0.0, 1.0) for c in tr.position_ned_m)
                cov = [0.0] * 21
                cov[0] = cov[6] = cov[11] = POS_SIGMA_M ** 2
                cov[15] = cov[18] = cov[20] = YAW_SIGMA_RAD ** 2
                self.send(M.MAVLink_vision_position_estimate_message(
                    t, x, y, z, 0.0, 0.0, yaw + YAW_SIGMA_RAD * g(0.0, 1.0), cov))
                self.fixes_sent += 1
            self.server.step()
            self._receive()

    def _receive(self) -> None:
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            for m in self.parser.parse_buffer(data) or []:
                kind = m.get_type()
                self.last[kind] = m
                if kind == "COMMAND_ACK":
                    self.acks[m.command] = m.result
                elif kind == "SYS_STATUS":
                    self.sys_status = m
                elif kind == "HOME_POSITION":
                    self.home_seen = True

    def run_until(self, pred: Any, max_s: float, what: str) -> None:
        for _ in range(int(max_s * self.server.cfg.rate_hz)):
            self.step()
            if pred():
                return
        raise AssertionError(f"no {what} within {max_s} s")


def _indoor(tmp_path: Path, seed: int) -> Mocap:
    """A vehicle whose GPS is failed off before its first fix (about 0.2 s after boot), as indoors."""
    server = SilServer(instance=0, speed=math.inf, state_dir=tmp_path / "state", seed=seed, feedback="estimator",
                       links=(UdpLinkSpec(0, None, "127.0.0.1", profile="onboard"),))
    mocap = Mocap(server)
    mocap.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    mocap.set_int_param("SYS_FAILURE_EN", 1)
    mocap.server.step()
    mocap.server.step()
    mocap.command(M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0)
    mocap.run_until(lambda: M.MAV_CMD_INJECT_FAILURE in mocap.acks, 0.15, "INJECT_FAILURE ack")
    assert mocap.acks[M.MAV_CMD_INJECT_FAILURE] == M.MAV_RESULT_ACCEPTED
    return mocap


def test_vision_only_hold(tmp_path: Path, seed: int = 5) -> None:
    mocap = _indoor(tmp_path, seed)
    server = mocap.server
    try:
        bus = server.bus
        gps_sub, lpos_sub = bus.subscription("sensor_gps"), bus.subscription("vehicle_local_position")
        prearm = M.MAV_SYS_STATUS_PREARM_CHECK
        mocap.run_until(lambda: mocap.sys_status is not None and mocap.sys_status.onboard_control_sensors_health
                        & prearm, 10.0, "pre-arm checks healthy on vision")
        vision_bit = M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        assert mocap.sys_status.onboard_control_sensors_health & vision_bit
        assert not mocap.sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS  # no GPS data

        mocap.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        mocap.run_until(lambda: M.MAV_CMD_COMPONENT_ARM_DISARM in mocap.acks, 0.5, "arm ack")
        assert mocap.acks.get(M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_ACCEPTED
        mocap.command(M.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 7))
        mocap.run_until(lambda: M.MAV_CMD_NAV_TAKEOFF in mocap.acks, 0.5, "takeoff ack")
        assert mocap.acks.get(M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
        alt = server.ap.params.get("MIS_TAKEOFF_ALT")
        mocap.run_until(lambda: -server.sim.state.position_ned[2] > alt - 0.1, 15.0, "takeoff altitude")
        mocap.step(int(3.0 * server.cfg.rate_hz))  # settle in Hold
        hold = server.sim.state.position_ned
        worst_xy = worst_z = 0.0
        bad = M.MAVLink_vision_position_estimate_message(0, math.nan, 0.0, -1e9, 0.0, 0.0, 0.0, [math.nan] + [0.0] * 20)
        for k in range(int(HOLD_S * server.cfg.rate_hz)):
            if k % 250 == 0:  # once a second the mocap also sends garbage
                mocap.send(bad)
            mocap.step()
            x, y, z = server.sim.state.position_ned
            worst_xy = max(worst_xy, math.hypot(x - hold[0], y - hold[1]))
            worst_z = max(worst_z, abs(z - hold[2]))
        print(f"vision-only hold over {HOLD_S:.0f} s: worst horizontal {worst_xy:.3f} m, vertical {worst_z:.3f} m")
        assert worst_xy <= HOLD_BOUND_XY_M and worst_z <= HOLD_BOUND_Z_M
        vision = server.mav.incoming.vision
        assert sum(vision.dropped.values()) == int(HOLD_S)  # every garbage message dropped, counted
        print(f"fixes sent {mocap.fixes_sent}, accepted {vision.accepted}, dropped {vision.dropped}, "
              f"t {server.t_s:.1f} s")
        assert mocap.fixes_sent - 1 <= vision.accepted <= mocap.fixes_sent  # the last may be in flight
        # no GPS ever: no geodetic origin, so no HOME_POSITION; the estimate stayed on vision
        assert gps_sub.latest() is None
        lp = lpos_sub.latest()
        assert lp.xy_valid and lp.z_valid and math.isnan(lp.ref_lat_deg)
        assert not mocap.home_seen
        assert server.ap.module("commander").armed
    finally:
        mocap.sock.close()
        server.close()


def test_a_global_origin_set_indoors_gives_a_global_position_and_home(tmp_path: Path) -> None:
    """SET_GPS_GLOBAL_ORIGIN with no GPS (MAVSDK's action.set_gps_global_origin, as indoor PX4 users
    do): the estimate gets that origin (GPS_GLOBAL_ORIGIN echoes it), GLOBAL_POSITION_INT is the
    vision position placed there, and home gets it at arming. In flight it cannot be moved."""
    mocap = _indoor(tmp_path, 3)
    server = mocap.server
    try:
        prearm = M.MAV_SYS_STATUS_PREARM_CHECK
        mocap.run_until(lambda: mocap.sys_status is not None and mocap.sys_status.onboard_control_sensors_health
                        & prearm, 10.0, "pre-arm checks healthy on vision")
        assert "GPS_GLOBAL_ORIGIN" not in mocap.last and "GLOBAL_POSITION_INT" not in mocap.last
        lat, lon, alt = 52.5200066, 13.4049540, 34.5
        mocap.send(M.MAVLink_set_gps_global_origin_message(1, round(lat * 1e7), round(lon * 1e7), round(alt * 1e3), 0))
        mocap.run_until(lambda: "GPS_GLOBAL_ORIGIN" in mocap.last and "GLOBAL_POSITION_INT" in mocap.last, 1.0,
                        "the origin echoed and a global position")
        o = mocap.last["GPS_GLOBAL_ORIGIN"]
        assert (o.latitude, o.longitude, o.altitude) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1e3))
        lp = server.bus.latest("vehicle_local_position")
        assert (lp.ref_lat_deg, lp.ref_alt_amsl_m) == (pytest.approx(lat, abs=1e-7), alt)
        gp = mocap.last["GLOBAL_POSITION_INT"]
        x, y, z = lp.position_ned_m
        glat, glon, galt = local_ned_to_global((x, y, z), lat, lon, alt)
        assert abs(gp.lat - glat * 1e7) <= 2 and abs(gp.lon - glon * 1e7) <= 2 and abs(gp.alt - galt * 1e3) <= 60
        mocap.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        mocap.run_until(lambda: mocap.home_seen, 1.0, "HOME_POSITION")
        home = server.bus.latest("home_position")
        assert home.valid and math.dist((home.lat_deg, home.lon_deg), (glat, glon)) < 1e-6
        texts = server.bus.subscription("statustext")
        mocap.send(M.MAVLink_set_gps_global_origin_message(1, round(lat * 1e7) + 1000, round(lon * 1e7), 0, 0))
        mocap.step(10)
        assert "Global origin: cannot move it in flight" in [t.text for t in texts.drain()]
        assert server.bus.latest("vehicle_local_position").ref_lat_deg == pytest.approx(lat, abs=1e-7)  # unchanged
    finally:
        mocap.sock.close()
        server.close()
