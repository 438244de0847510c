"""Component metadata at the wire level (lockstep harness, pymavlink frames): COMPONENT_METADATA and
COMPONENT_INFORMATION on request, the general and parameter files over FTP (xz JSON, as PX4 serves
them), read-only, and nothing of it without FTP."""

from __future__ import annotations

import json
import lzma
import math
import zlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import UdpLinkSpec
from mavfc.modules.mavlink import ftp as F
from mavfc.modules.mavlink.metadata import parameter_metadata
from mavfc.params import Param, ParamRegistry
from tests.mavlink.mavlink_harness import Gcs, Vehicle, of_type
from tests.mavlink.test_ftp_protocol import Client, ack, nak


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[tuple[Client, Gcs, Vehicle]]:
    (tmp_path / "state").mkdir()
    v = Vehicle(links=(UdpLinkSpec(0, None, "127.0.0.1"),), ftp=F.FtpConfig.for_vehicle(None, tmp_path / "state"))
    gcs = Gcs(v.port)
    yield Client(v, gcs), gcs, v
    gcs.close()
    v.close()


def _fetch(c: Client, path: bytes) -> bytes:
    """OpenFileRO + ReadFile to the end, as a client downloads a file."""
    opened = c.call(F.OP_OPEN_FILE_RO, path)
    size = int.from_bytes(ack(opened), "little")
    data = b""
    while len(data) < size:
        data += ack(c.call(F.OP_READ_FILE, session=opened[1], offset=len(data), size=F.MAX_DATA))
    c.call(F.OP_TERMINATE_SESSION, session=opened[1])
    return data


def _request(gcs: Gcs, v: Vehicle, msg_id: int) -> list:  # type: ignore[type-arg]
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, msg_id)
    return gcs.collect(v, 5)


def test_component_metadata_points_at_files_that_describe_every_parameter(rig) -> None:  # type: ignore[no-untyped-def]
    c, gcs, v = rig
    got = _request(gcs, v, M.MAVLINK_MSG_ID_COMPONENT_METADATA)
    assert of_type(got, "COMMAND_ACK")[-1].result == M.MAV_RESULT_ACCEPTED
    cm = of_type(got, "COMPONENT_METADATA")[-1]
    assert cm.uri == "mftp://etc/extras/component_general.json.xz"
    general_xz = _fetch(c, cm.uri[len("mftp://"):].encode())
    assert zlib.crc32(general_xz) == cm.file_crc
    general = json.loads(lzma.decompress(general_xz))
    assert general["version"] == 1
    (ptype,) = general["metadataTypes"]
    assert ptype["type"] == M.COMP_METADATA_TYPE_PARAMETER
    params_xz = _fetch(c, ptype["uri"][len("mftp://"):].encode())
    assert zlib.crc32(params_xz) == ptype["fileCrc"]
    doc = json.loads(lzma.decompress(params_xz))
    assert [p["name"] for p in doc["parameters"]] == v.ap.params.names()
    # the older COMPONENT_INFORMATION (QGroundControl before 4.3) names the same file
    ci = of_type(_request(gcs, v, M.MAVLINK_MSG_ID_COMPONENT_INFORMATION), "COMPONENT_INFORMATION")[-1]
    assert ci.general_metadata_uri == cm.uri and ci.general_metadata_file_crc == cm.file_crc


def test_the_metadata_cannot_be_changed_over_ftp(rig) -> None:  # type: ignore[no-untyped-def]
    c, gcs, v = rig
    # nothing is written until a client asks for the URI (no start pays for unread metadata)
    assert nak(c.call(F.OP_LIST_DIRECTORY, b"/etc/extras")) == F.ERR_EOF
    _request(gcs, v, M.MAVLINK_MSG_ID_COMPONENT_METADATA)
    for op, data in ((F.OP_CREATE_FILE, b"/etc/extras/parameters.json.xz"),
                     (F.OP_OPEN_FILE_WO, b"/etc/extras/component_general.json.xz"),
                     (F.OP_REMOVE_FILE, b"/etc/extras/parameters.json.xz"),
                     (F.OP_CREATE_DIRECTORY, b"/etc/extras/x"),
                     (F.OP_RENAME, b"/etc/extras/parameters.json.xz\0/etc/extras/p.xz")):
        assert nak(c.call(op, data)) == F.ERR_FAIL_FILE_PROTECTED, op
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/etc/extras")).count(b"\0") == 2  # both still there


def test_no_ftp_no_metadata() -> None:
    v = Vehicle(links=(UdpLinkSpec(0, None, "127.0.0.1"),))
    gcs = Gcs(v.port)
    try:
        for mid in (M.MAVLINK_MSG_ID_COMPONENT_METADATA, M.MAVLINK_MSG_ID_COMPONENT_INFORMATION):
            got = _request(gcs, v, mid)
            assert of_type(got, "COMMAND_ACK")[-1].result == M.MAV_RESULT_UNSUPPORTED
    finally:
        gcs.close()
        v.close()


def test_parameter_entries_follow_the_schema() -> None:
    reg = ParamRegistry()
    reg.declare((Param("MPC_XY_CRUISE", 5.0, 0.1, 20.0, unit="m/s", description="Cruise speed (missions); more"),
                 Param("MAV_SYS_ID", 1, 1, 254, "int", "", "MAVLink system id (takes effect at restart)"),
                 Param("FOO_GAIN", 1.0)))
    by_name = {p["name"]: p for p in parameter_metadata(reg)["parameters"]}
    cruise, sysid, foo = by_name["MPC_XY_CRUISE"], by_name["MAV_SYS_ID"], by_name["FOO_GAIN"]
    assert cruise == {"name": "MPC_XY_CRUISE", "type": "Float", "default": 5.0, "group": "MPC",
                      "shortDesc": "Cruise speed", "longDesc": "Cruise speed (missions); more",
                      "rebootRequired": False, "units": "m/s", "min": 0.1, "max": 20.0, "decimalPlaces": 3}
    assert sysid["type"] == "Int32" and sysid["rebootRequired"] is True and sysid["decimalPlaces"] == 0
    assert "min" not in foo and "max" not in foo and "shortDesc" not in foo  # no infinite bounds in JSON
    assert not any(isinstance(x, float) and not math.isfinite(x) for x in foo.values())
