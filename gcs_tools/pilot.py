"""The paper's "command sender", over MAVLink: switch mode and send the paper's commands.

    python -m gcs_tools.pilot arm
    python -m gcs_tools.pilot mode POSCTL              # or ACRO, STABILIZED, ALTCTL, OFFBOARD, HOLD ...
    python -m gcs_tools.pilot takeoff
    python -m gcs_tools.pilot goto 2 2 -3               # offboard position, local NED metres
    python -m gcs_tools.pilot rates 0.05 0 0 0.62       # offboard body rates (rad/s) + thrust, 3 s
    python -m gcs_tools.pilot land

It talks to ``mavfc sil`` (or the Pi) the way QGroundControl does: pymavlink on UDP port 14550.
"""

from __future__ import annotations

import argparse
import math
import time

from pymavlink import mavutil

PX4_MODES = {"MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "TAKEOFF": (4, 2), "HOLD": (4, 3),
             "MISSION": (4, 4), "RTL": (4, 5), "LAND": (4, 6), "ACRO": (5, 0), "OFFBOARD": (6, 0),
             "STABILIZED": (7, 0)}


def connect(url: str) -> mavutil.mavfile:
    conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    hb = conn.wait_heartbeat(timeout=10)
    if hb is None:
        raise SystemExit(f"no heartbeat on {url}")
    return conn


def command(conn: mavutil.mavfile, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(conn.target_system, 1, cmd, 0, *p)
    ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
    result = ack.result if ack is not None else -1
    print(f"command {cmd}: result {result}")
    return result


def stream(conn: mavutil.mavfile, seconds: float, send) -> None:  # type: ignore[no-untyped-def]
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        send()
        time.sleep(0.05)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="udpin:0.0.0.0:14550")
    ap.add_argument("verb", choices=["arm", "disarm", "mode", "takeoff", "land", "rtl", "goto", "rates"])
    ap.add_argument("args", nargs="*")
    a = ap.parse_args(argv)
    conn = connect(a.url)
    mav = conn.mav
    if a.verb in ("arm", "disarm"):
        return 0 if command(conn, 400, 1.0 if a.verb == "arm" else 0.0) == 0 else 1
    if a.verb == "mode":
        main_mode, sub = PX4_MODES[a.args[0].upper()]
        return 0 if command(conn, 176, 1.0, main_mode, sub) == 0 else 1
    if a.verb == "takeoff":
        return 0 if command(conn, 22, *[math.nan] * 7) == 0 else 1
    if a.verb in ("land", "rtl"):
        return 0 if command(conn, 21 if a.verb == "land" else 20) == 0 else 1
    if a.verb == "goto":
        x, y, z = (float(v) for v in a.args[:3])

        def send_pos() -> None:
            mav.set_position_target_local_ned_send(0, conn.target_system, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED,
                                                   0b0000_1111_1111_1000, x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)

        stream(conn, 0.5, send_pos)
        command(conn, 176, 1.0, *PX4_MODES["OFFBOARD"])
        stream(conn, float(a.args[3]) if len(a.args) > 3 else 10.0, send_pos)
        return 0
    if a.verb == "rates":
        r, p, y, thrust = (float(v) for v in a.args[:4])

        def send_rates() -> None:
            mav.set_attitude_target_send(0, conn.target_system, 1, 0b1000_0000, [1, 0, 0, 0], r, p, y, thrust)

        stream(conn, 0.5, send_rates)
        command(conn, 176, 1.0, *PX4_MODES["OFFBOARD"])
        stream(conn, float(a.args[4]) if len(a.args) > 4 else 3.0, send_rates)
        return 0
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
