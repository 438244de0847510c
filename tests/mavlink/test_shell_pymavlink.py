"""The MAVLink shell (SERIAL_CONTROL, device SHELL) with pymavlink as the console, lockstep."""

from __future__ import annotations

from typing import Any

import pytest
from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import VehicleAttitude

SHELL = M.SERIAL_CONTROL_DEV_SHELL
FLAGS = M.SERIAL_CONTROL_FLAG_RESPOND | M.SERIAL_CONTROL_FLAG_EXCLUSIVE | M.SERIAL_CONTROL_FLAG_MULTI


def send(g: Gcs, text: str, flags: int = FLAGS, device: int = SHELL) -> None:
    raw = text.encode()
    for i in range(0, len(raw), 70):
        part = raw[i:i + 70]
        g.send(M.MAVLink_serial_control_message(device, flags, 0, 0, len(part), part + bytes(70 - len(part))))


def output(msgs: list[Any]) -> str:
    replies = [m for m in of_type(msgs, "SERIAL_CONTROL")]
    assert all(m.flags & M.SERIAL_CONTROL_FLAG_REPLY and m.device == SHELL for m in replies)
    return b"".join(bytes(m.data[:m.count]) for m in replies).decode().replace("\r\n", "\n")


def run(v: Vehicle, g: Gcs, text: str, steps: int = 10) -> str:
    send(g, text)
    return output(g.collect(v, steps))


def test_help_and_unknown(vehicle: Vehicle, gcs: Gcs) -> None:
    out = run(vehicle, gcs, "help\n")
    assert out.startswith("help\n") and "listener TOPIC" in out and out.endswith("nsh> ")
    assert "frobnicate: command not found" in run(vehicle, gcs, "frobnicate\n")


def test_param_show_and_set(vehicle: Vehicle, gcs: Gcs) -> None:
    out = run(vehicle, gcs, "param show MAV_*\n")
    assert "MAV_SYS_ID" in out and "MAV_0_RATE" in out and "SYS_AUTOSTART" not in out
    assert "SYS_AUTOSTART: 4002" in run(vehicle, gcs, "param set SYS_AUTOSTART 4002\n")
    assert vehicle.ap.params.get("SYS_AUTOSTART") == 4002
    out = run(vehicle, gcs, "param set SYS_AUTOSTART 1e12\n")
    assert "refused" in out and vehicle.ap.params.get("SYS_AUTOSTART") == 4002
    assert "refused" in run(vehicle, gcs, "param set NO_SUCH 1\n")


def test_listener_prints_n_messages(vehicle: Vehicle, gcs: Gcs) -> None:
    send(gcs, "listener vehicle_attitude -n 3\n")
    msgs = []
    for i in range(6):
        t = vehicle.now()
        vehicle.publish("vehicle_attitude", VehicleAttitude(t, t, (1.0, 0.0, 0.0, float(i) * 0.0)))
        msgs += gcs.collect(vehicle, 2)
    msgs += gcs.collect(vehicle, 5)
    out = output(msgs)
    assert out.count("TOPIC: vehicle_attitude") == 3 and "q_wxyz: [1, 0, 0, 0]" in out
    assert out.endswith("nsh> ")


def test_listener_times_out_and_bad_topic(vehicle: Vehicle, gcs: Gcs) -> None:
    send(gcs, "listener battery_status\n")
    out = output(gcs.collect(vehicle, 400))
    assert "no (more) battery_status messages" in out and out.endswith("nsh> ")
    assert "unknown topic attitude" in run(vehicle, gcs, "listener attitude\n")
    assert "vehicle_attitude" in run(vehicle, gcs, "listener attitude\n")  # suggestions


def test_status_and_top(vehicle: Vehicle, gcs: Gcs) -> None:
    vehicle.status(armed=True)
    out = run(vehicle, gcs, "status\n")
    assert "armed: True" in out and "mode: MANUAL" in out
    out = run(vehicle, gcs, "top\n")
    assert "mavlink" in out and "100 Hz" in out


def test_line_split_across_messages_and_no_respond(vehicle: Vehicle, gcs: Gcs) -> None:
    send(gcs, "param sh")
    assert output(gcs.collect(vehicle, 3)) == ""
    assert "MAV_SYS_ID" in run(vehicle, gcs, "ow MAV_SYS_ID\n")
    send(gcs, "param set SYS_AUTOSTART 4003\n", flags=0)  # MAVSDK 4.1's first command has no RESPOND
    assert "4003" in output(gcs.collect(vehicle, 5)) and vehicle.ap.params.get("SYS_AUTOSTART") == 4003
    send(gcs, "help\n", device=0)  # another serial device: not ours
    assert output(gcs.collect(vehicle, 5)) == ""


@pytest.mark.parametrize("budget", [4608.0])
def test_long_output_within_budget(vehicle: Vehicle, gcs: Gcs, budget: float) -> None:
    vehicle.mod.links[0].set_budget(budget, 600)
    gcs.collect(vehicle, 100)
    before = gcs.rx_bytes
    send(gcs, "param show\n")
    msgs = gcs.collect(vehicle, 300)
    assert (gcs.rx_bytes - before) / 3.0 <= budget * 1.05
    out = output(msgs)
    assert out.rstrip().endswith("nsh>") and "parameters" in out
