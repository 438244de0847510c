"""The paper's square flown over MAVLink by a pymavlink ground station: takeoff, the square
(2,2) -> (-2,2) -> (-2,-2) -> (2,-2) -> (2,2) at 2 m as a mission, a 5 s hold at the last
waypoint, land. Accuracy is judged on the ground truth the simulator sends as SIM_STATE
(component 51), the same for ``mavfc sil`` and ``mavfc run --emulate``."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from pymavlink import mavutil

from mavfc.frames import global_to_local_ned, local_ned_to_global
from mavfc.mavlink_dialect import mavlink as M
from sim.experiments import EXPERIMENT_PARAMS

HOME = (47.397742, 8.545594, 488.0)
SQUARE = [(2.0, 2.0), (-2.0, 2.0), (-2.0, -2.0), (2.0, -2.0), (2.0, 2.0)]
ALT_M = 2.0
ACCEPT_M = 0.2
HOLD_S = 5.0  # simulated seconds at the last waypoint


@dataclass
class SquareResult:
    reached: list[int] = field(default_factory=list)
    cross_track_max_m: float = math.nan  # largest distance from the square's legs while flying it
    final_error_max_m: float = math.nan  # largest horizontal distance from (2,2) in the hold
    altitude_error_max_m: float = math.nan  # in the hold
    landed_disarmed: bool = False
    truth_samples: int = 0


def _segment_distance(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


class Gcs:
    def __init__(self, port: int) -> None:
        c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        c.mav = M.MAVLink(c, srcSystem=255, srcComponent=190)
        c.mav.robust_parsing = True
        c.first_byte = False
        self.conn = c
        self.truth: list[tuple[float, float, float, float]] = []  # time_boot-free: (wall, n, e, d)
        self.reached: list[int] = []
        self.last: dict[str, object] = {}
        self._next_hb = 0.0

    def close(self) -> None:
        self.conn.close()

    def pump(self, timeout: float = 0.05) -> object | None:
        """Receive one message; keep the GCS heartbeat going; record truth and progress."""
        now = time.monotonic()
        if now >= self._next_hb:
            self._next_hb = now + 0.5
            self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None:
            return None
        t = m.get_type()
        if t == "SIM_STATE":
            n, e, d = global_to_local_ned(m.lat_int * 1e-7, m.lon_int * 1e-7, m.alt, *HOME)
            self.truth.append((now, n, e, d))
        elif t == "MISSION_ITEM_REACHED":
            if not self.reached or self.reached[-1] != m.seq:
                self.reached.append(m.seq)
        if m.get_srcComponent() == 1:
            self.last[t] = m
        return m

    def wait(self, pred, timeout: float, what: str):  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.pump()
            if m is not None and pred(m):
                return m
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def command(self, cmd: int, *params: float, timeout: float = 5.0) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(3):
            self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
            try:
                ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, timeout / 3,
                                f"COMMAND_ACK {cmd}")
            except AssertionError:
                continue
            assert ack.result == 0, f"command {cmd} refused: result {ack.result}"
            return
        raise AssertionError(f"no COMMAND_ACK for {cmd}")

    def upload_square(self) -> None:
        pts = [local_ned_to_global((n, e, 0.0), *HOME) for n, e in SQUARE]
        self.conn.mav.mission_count_send(1, 1, len(pts), 0)
        while True:
            m = self.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 5,
                          "mission request")
            if m.get_type() == "MISSION_ACK":
                assert m.type == M.MAV_MISSION_ACCEPTED, m
                return
            lat, lon, _ = pts[m.seq]
            self.conn.mav.mission_item_int_send(1, 1, m.seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1,
                                                0.0, ACCEPT_M, 0.0, math.nan, int(round(lat * 1e7)),
                                                int(round(lon * 1e7)), ALT_M, 0)


PAPER_SPEED_M_S = EXPERIMENT_PARAMS["MPC_XY_CRUISE"]  # the speed the paper's experiments fly


def fly_square(port: int, speed: float) -> SquareResult:
    """Fly the square against a vehicle whose link sends to ``port``; ``speed`` is the simulation
    speed factor (to convert the hold from simulated to wall seconds)."""
    g = Gcs(port)
    res = SquareResult()
    try:
        g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 15, "heartbeat")
        g.wait(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health
               & M.MAV_SYS_STATUS_PREARM_CHECK, 20, "pre-arm checks healthy")
        # The paper's follower stops at every point of the square, as the experiments do; PX4's
        # missions fly through them (MPC_XY_TRAJ_P), which on a 4 m box at 0.2 m radius measures
        # the designed corner-cutting rather than the control. Set it as a user would.
        g.conn.mav.param_set_send(1, 1, b"MPC_XY_TRAJ_P", 0.0, M.MAV_PARAM_TYPE_REAL32)
        g.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MPC_XY_TRAJ_P" and m.param_value == 0.0,
               5, "MPC_XY_TRAJ_P 0")
        g.upload_square()
        g.command(400, 1)  # arm
        g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)  # takeoff to MIS_TAKEOFF_ALT
        g.wait(lambda m: m.get_type() == "SIM_STATE" and g.truth[-1][3] < -0.9 * 2.5, 60 / speed + 20, "takeoff")
        g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
               and m.custom_mode == (4 << 16 | 3 << 24), 60 / speed + 20, "Hold after takeoff")
        # The paper's square is a 4 m box flown slowly; at PX4's 5 m/s cruise it would be a test of
        # corner cutting. DO_CHANGE_SPEED (ground speed) to the experiments' 1 m/s, as a user would.
        g.command(178, 1, PAPER_SPEED_M_S, -1, 0)
        start = len(g.truth)
        g.command(300, 0, len(SQUARE) - 1)  # MISSION_START
        g.wait(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == len(SQUARE) - 1, 120 / speed + 30,
               "last waypoint reached")
        end = len(g.truth)
        t_hold = time.monotonic() + HOLD_S / speed
        while time.monotonic() < t_hold:
            g.pump()
        hold = [s for s in g.truth[end:] if s[0] >= t_hold - 0.5 * HOLD_S / speed]  # last half of the hold
        legs = [((0.0, 0.0), SQUARE[0])] + [(SQUARE[i], SQUARE[i + 1]) for i in range(len(SQUARE) - 1)]
        flying = g.truth[start:end]
        res.cross_track_max_m = max(min(_segment_distance(n, e, a, b) for a, b in legs) for _, n, e, _ in flying)
        gx, gy = SQUARE[-1]
        res.final_error_max_m = max(math.hypot(n - gx, e - gy) for _, n, e, _ in hold)
        res.altitude_error_max_m = max(abs(-d - ALT_M) for *_, d in hold)
        g.command(21, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)  # land where it is
        g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
               and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, 60 / speed + 30, "landed and disarmed")
        res.landed_disarmed = g.truth[-1][3] > -0.1
        res.reached = list(g.reached)
        res.truth_samples = len(g.truth)
    finally:
        g.close()
    return res
