"""The generated dialect: deterministic, complete, and found again without regenerating."""

from __future__ import annotations

from pathlib import Path

import mavfc.mavlink_dialect as dialect
from mavfc.mavlink_dialect import mavlink


def test_module_has_the_messages_we_need() -> None:
    for name in ("HEARTBEAT", "PROTOCOL_VERSION", "SIM_STATE", "AUTOPILOT_VERSION", "PARAM_ERROR",
                 "COMMAND_ACK", "MISSION_ITEM_INT", "SET_POSITION_TARGET_GLOBAL_INT"):
        assert hasattr(mavlink, f"MAVLINK_MSG_ID_{name}"), name
    assert mavlink.WIRE_PROTOCOL_VERSION == "2.0"
    assert mavlink.DIALECT == "mavfc"
    pv = mavlink.mavlink_map[mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION]
    assert pv.id == 300 and pv.crc_extra == 217  # upstream's CRC_EXTRA: same wire format as PX4/QGC


def test_protocol_version_round_trip() -> None:
    tx = mavlink.MAVLink(None, 1, 1)
    buf = mavlink.MAVLink_protocol_version_message(200, 100, 200, [1] * 8, [2] * 8).pack(tx)
    rx = mavlink.MAVLink(None, 0, 0)
    m = rx.parse_buffer(buf)[0]
    assert m.get_type() == "PROTOCOL_VERSION" and (m.version, m.min_version, m.max_version) == (200, 100, 200)
    assert list(m.spec_version_hash) == [1] * 8


def test_generation_is_deterministic(tmp_path: Path) -> None:
    a = dialect.generate(tmp_path / "a")
    b = dialect.generate(tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    # ... and equal to what the import uses (named after the XML hash)
    assert dialect.module_path().read_bytes() == a.read_bytes()
    assert dialect.source_hash() in dialect.module_path().name


def test_hash_covers_included_files() -> None:
    files = {p.name for p in dialect.xml_files(dialect.dialect_dir() / "mavfc.xml")}
    assert files == {"mavfc.xml", "common.xml", "standard.xml", "minimal.xml"}


def test_changed_xml_changes_the_hash(tmp_path: Path) -> None:
    src = dialect.dialect_dir()
    for f in ("mavfc.xml", "common.xml", "standard.xml", "minimal.xml"):
        (tmp_path / f).write_bytes((src / f).read_bytes())
    h1 = dialect.source_hash(tmp_path / "mavfc.xml")
    assert h1 == dialect.source_hash()
    (tmp_path / "minimal.xml").write_text((src / "minimal.xml").read_text() + "\n<!-- changed -->\n")
    assert dialect.source_hash(tmp_path / "mavfc.xml") != h1


def test_read_only_package_dir_falls_back_to_cache(tmp_path: Path, monkeypatch) -> None:
    pkg, cache = tmp_path / "pkg", tmp_path / "cache"
    monkeypatch.setattr(dialect, "_cache_dirs", lambda: [pkg, cache])
    monkeypatch.setattr(dialect, "_writable", lambda d: d != pkg)
    p = dialect.module_path()
    assert p.parent == cache and p.is_file()
    assert dialect.module_path() == p  # found again, not regenerated


def test_readme_pins_the_upstream_files() -> None:
    import hashlib

    d = dialect.dialect_dir()
    readme = (d / "README.md").read_text()
    for f in ("common.xml", "standard.xml", "minimal.xml"):
        assert f"{hashlib.sha256((d / f).read_bytes()).hexdigest()}  {f}" in readme, f
