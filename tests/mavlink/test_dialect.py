"""The generated dialect: complete, deterministic, generated from the pinned XML, and regenerated in
a source checkout only when it is missing or stale (an installed mavfc never generates: see
tests/packaging/test_fresh_install.py)."""

from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path

import mavfc.mavlink_dialect as dialect
from mavfc.mavlink_dialect import build, mavlink


def _root_xml() -> Path:
    return dialect.dialect_dir() / "mavfc.xml"


def test_module_has_the_messages_we_need() -> None:
    for name in ("HEARTBEAT", "PROTOCOL_VERSION", "SIM_STATE", "AUTOPILOT_VERSION", "PARAM_ERROR",
                 "COMMAND_ACK", "MISSION_ITEM_INT", "SET_POSITION_TARGET_GLOBAL_INT"):
        assert hasattr(mavlink, f"MAVLINK_MSG_ID_{name}"), name
    assert mavlink.WIRE_PROTOCOL_VERSION == "2.0"
    assert mavlink.DIALECT == "mavfc"
    pv = mavlink.mavlink_map[mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION]
    assert pv.id == 300 and pv.crc_extra == 217  # upstream's CRC_EXTRA: same wire format as PX4/QGC
    # the component information protocol, which the pinned common lacks: upstream's CRC_EXTRAs
    assert mavlink.mavlink_map[mavlink.MAVLINK_MSG_ID_COMPONENT_METADATA].crc_extra == 182
    assert mavlink.mavlink_map[mavlink.MAVLINK_MSG_ID_COMPONENT_INFORMATION].crc_extra == 0
    assert build.MODULE_NAME == dialect.MODULE_NAME


def test_protocol_version_round_trip() -> None:
    tx = mavlink.MAVLink(None, 1, 1)
    buf = mavlink.MAVLink_protocol_version_message(200, 100, 200, [1] * 8, [2] * 8).pack(tx)
    rx = mavlink.MAVLink(None, 0, 0)
    m = rx.parse_buffer(buf)[0]
    assert m.get_type() == "PROTOCOL_VERSION" and (m.version, m.min_version, m.max_version) == (200, 100, 200)
    assert list(m.spec_version_hash) == [1] * 8


def test_generation_is_deterministic_and_is_what_the_import_uses(tmp_path: Path) -> None:
    a = build.generate(tmp_path / "a", _root_xml(), compile_bytecode=False)
    b = build.generate(tmp_path / "b", _root_xml(), compile_bytecode=False)
    assert a.read_bytes() == b.read_bytes()
    assert dialect.module_path().read_bytes() == a.read_bytes()
    assert build.recorded_hash(a) == build.source_hash(_root_xml())
    assert not list((tmp_path / "a").glob(".mavgen-*"))  # the temp folder is cleaned up


def test_generate_writes_bytecode_for_this_interpreter(tmp_path: Path) -> None:
    path = build.generate(tmp_path, _root_xml())
    assert Path(importlib.util.cache_from_source(str(path))).is_file()


def test_checkout_regenerates_only_when_missing_or_stale(tmp_path: Path) -> None:
    out = tmp_path / "_generated"
    first = build.ensure_current(out, _root_xml())  # missing: generated
    stamp = first.stat().st_mtime_ns
    os.utime(first, ns=(stamp - 10**9, stamp - 10**9))
    stamp = first.stat().st_mtime_ns
    assert build.ensure_current(out, _root_xml()).stat().st_mtime_ns == stamp  # current: untouched
    text = first.read_text()
    first.write_text(text.replace(build.source_hash(_root_xml()), "0" * 16, 1))  # stale digest
    assert build.recorded_hash(first) == "0" * 16
    build.ensure_current(out, _root_xml())
    assert build.recorded_hash(first) == build.source_hash(_root_xml())
    cfile = Path(importlib.util.cache_from_source(str(first)))
    cfile.unlink()  # bytecode lost (git clean, another Python): only the bytecode is rewritten
    stamp = first.stat().st_mtime_ns
    build.ensure_current(out, _root_xml())
    assert cfile.is_file() and first.stat().st_mtime_ns == stamp


def test_hash_covers_included_files() -> None:
    files = {p.name for p in build.xml_files(_root_xml())}
    assert files == {"mavfc.xml", "common.xml", "standard.xml", "minimal.xml"}


def test_changed_xml_changes_the_hash(tmp_path: Path) -> None:
    src = dialect.dialect_dir()
    for f in ("mavfc.xml", "common.xml", "standard.xml", "minimal.xml"):
        (tmp_path / f).write_bytes((src / f).read_bytes())
    h1 = build.source_hash(tmp_path / "mavfc.xml")
    assert h1 == build.source_hash(_root_xml())
    (tmp_path / "minimal.xml").write_text((src / "minimal.xml").read_text() + "\n<!-- changed -->\n")
    assert build.source_hash(tmp_path / "mavfc.xml") != h1


def test_readme_pins_the_upstream_files() -> None:
    d = dialect.dialect_dir()
    readme = (d / "README.md").read_text()
    for f in ("common.xml", "standard.xml", "minimal.xml"):
        assert f"{hashlib.sha256((d / f).read_bytes()).hexdigest()}  {f}" in readme, f
