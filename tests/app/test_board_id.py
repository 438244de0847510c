"""The board's unique id for AUTOPILOT_VERSION: a Pi's SoC serial, else the machine id, else none."""

from __future__ import annotations

from pathlib import Path

from mavfc.app.board_id import board_uid, parse_uid

PI_CPUINFO = ("processor\t: 0\nHardware\t: BCM2835\nRevision\t: c03114\nSerial\t\t: 10000000abcdef01\n"
              "Model\t\t: Raspberry Pi 4\n")


def test_the_pi_serial_first_then_the_machine_id_then_none() -> None:
    assert parse_uid(PI_CPUINFO, "0" * 32) == bytes.fromhex("10000000abcdef01")
    mid = "3d1219c7c4c5404aaa1f6d2a48adfda4"
    assert parse_uid("processor : 0\nSerial : 0000000000000000\n", mid + "\n") == bytes.fromhex(mid)  # zero serial
    assert parse_uid("model name : x86\n", mid) == bytes.fromhex(mid)
    assert parse_uid("", "") is None and parse_uid("", "0" * 32) is None and parse_uid("", "not-hex") is None


def test_unreadable_files_give_none(tmp_path: Path) -> None:
    assert board_uid(tmp_path / "no-cpuinfo", tmp_path / "no-machine-id") is None
    (tmp_path / "cpuinfo").write_text(PI_CPUINFO)
    assert board_uid(tmp_path / "cpuinfo", tmp_path / "no-machine-id") == bytes.fromhex("10000000abcdef01")
