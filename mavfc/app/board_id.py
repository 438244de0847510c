"""The board's own unique id, for AUTOPILOT_VERSION (``uid``, ``uid2``): what MAVSDK's
``info.get_identification`` reports and what tells two vehicles with the same sysid apart.

PX4 sends its microcontroller's factory UID. A Raspberry Pi's equivalent is the SoC serial number
in ``/proc/cpuinfo`` (``Serial : 10000000abcdef01``); elsewhere (a Pi OS image without it, a PC
running HIL) the systemd ``/etc/machine-id`` identifies the installation. The simulator keeps
its fixed id, as PX4 SITL does, so runs stay the same. Read once at start, never in flight.
"""

from __future__ import annotations

import re
from pathlib import Path

_SERIAL = re.compile(r"^Serial\s*:\s*([0-9a-fA-F]{8,16})\s*$", re.MULTILINE)
_MACHINE_ID = re.compile(r"^([0-9a-fA-F]{32})\s*$")


def parse_uid(cpuinfo: str = "", machine_id: str = "") -> bytes | None:
    """The SoC serial (8 bytes, big-endian) if ``cpuinfo`` has a non-zero one, else the machine id
    (16 bytes), else None."""
    m = _SERIAL.search(cpuinfo)
    if m and int(m.group(1), 16):
        return int(m.group(1), 16).to_bytes(8, "big")
    m = _MACHINE_ID.match(machine_id.strip())
    if m and int(m.group(1), 16):
        return bytes.fromhex(m.group(1))
    return None


def board_uid(cpuinfo: Path = Path("/proc/cpuinfo"), machine_id: Path = Path("/etc/machine-id")) -> bytes | None:
    """:func:`parse_uid` of this machine's files; None when neither is there or readable."""

    def read(p: Path) -> str:
        try:
            return p.read_text(errors="replace")
        except OSError:
            return ""

    return parse_uid(read(cpuinfo), read(machine_id))
