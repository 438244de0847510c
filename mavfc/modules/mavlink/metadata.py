"""Component metadata (MAVLink's component information protocol): what QGroundControl and MAVSDK's
``component_metadata`` plugin read to describe our parameters: name, type, description, units,
default, range, group, reboot needed.

Why: a ground station knows PX4's own parameters from the metadata it ships for PX4's version,
but not ours (``PAP_XY_P``, ``NAV_LINE_STEP``, the ``FLW_TGT_*`` ranges we accept, ...); without
metadata QGroundControl's parameter editor shows them as bare numbers with no range. PX4 serves the
same thing the same way, so a client needs nothing new:

* REQUEST_MESSAGE COMPONENT_METADATA (397; or the older COMPONENT_INFORMATION, 395) answers with
  the URI of the *general* metadata, ``mftp://etc/extras/component_general.json.xz``, and its CRC32;
* the client downloads it over MAVLink FTP: a JSON file (``general.schema.json``) listing the
  metadata types and their URIs, here the parameters (COMP_METADATA_TYPE_PARAMETER),
  ``mftp://etc/extras/parameters.json.xz`` (``parameter.schema.json``);
* the files are xz-compressed JSON, as PX4's (both clients inflate ``.xz``); the CRCs are zlib's
  CRC32 of the files as served (clients use them as cache keys).

The files are written on the first request for them (COMPONENT_METADATA / COMPONENT_INFORMATION),
from the parameter declarations of the stack it runs in (so a different build describes its own
parameters), into a private directory served read-only as ``/etc/extras``; only when FTP is on
(it is how they are fetched). No FTP, no metadata: COMPONENT_METADATA is then unsupported, as for
a PX4 built without it.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import zlib
from pathlib import Path
from typing import Any

from mavfc.modules.mavlink.streams_base import Encoder, M
from mavfc.params import ParamRegistry

MOUNT = "/etc/extras"
GENERAL_FILE = "component_general.json.xz"
PARAMETER_FILE = "parameters.json.xz"
URI_PREFIX = "mftp://etc/extras/"


def parameter_metadata(params: ParamRegistry) -> dict[str, Any]:
    """``parameter.schema.json`` for every declared parameter."""
    out = []
    for name in params.names():
        p = params.declaration(name)
        entry: dict[str, Any] = {"name": p.name, "type": "Int32" if p.is_int else "Float", "default": p.default,
                                 "group": p.name.split("_", 1)[0]}
        if p.description:
            entry["shortDesc"] = p.description.split(";")[0].split(" (")[0][:120]
            entry["longDesc"] = p.description
            entry["rebootRequired"] = "restart" in p.description or "reboot" in p.description
        if p.unit:
            entry["units"] = p.unit
        if p.min > -float("inf"):
            entry["min"] = p.min
        if p.max < float("inf"):
            entry["max"] = p.max
        entry["decimalPlaces"] = 0 if p.is_int else 3
        out.append(entry)
    return {"version": 1, "parameters": out}


def general_metadata(param_crc: int, vendor: str = "mavfc", model: str = "mavfc") -> dict[str, Any]:
    """``general.schema.json``: the metadata types this component describes, with their URIs."""
    return {"version": 1, "vendorName": vendor, "modelName": model,
            "metadataTypes": [{"type": M.COMP_METADATA_TYPE_PARAMETER, "uri": URI_PREFIX + PARAMETER_FILE,
                               "fileCrc": param_crc}]}


def _xz(doc: dict[str, Any]) -> bytes:
    import lzma  # only when a client asks: most flights never do, and the vehicle starts without it

    return lzma.compress(json.dumps(doc, separators=(",", ":")).encode(), format=lzma.FORMAT_XZ, preset=1)


class MetadataFiles:
    """The two files in a private directory (removed by :meth:`close`), and what COMPONENT_METADATA
    says about them. The directory exists from the start (FTP serves it); the files are written
    the first time a client asks for COMPONENT_METADATA or COMPONENT_INFORMATION, which is how a
    client learns their URI, so no start pays for metadata nobody reads."""

    def __init__(self, params: ParamRegistry) -> None:
        self.directory = Path(tempfile.mkdtemp(prefix="mavfc-metadata-"))
        self._params = params
        self.uri = URI_PREFIX + GENERAL_FILE
        self._crc: int | None = None

    @property
    def crc(self) -> int:
        """The general file's CRC32, writing both files first if they are not yet there."""
        if self._crc is None:
            param_bytes = _xz(parameter_metadata(self._params))
            (self.directory / PARAMETER_FILE).write_bytes(param_bytes)
            general = _xz(general_metadata(zlib.crc32(param_bytes)))
            (self.directory / GENERAL_FILE).write_bytes(general)
            self._crc = zlib.crc32(general)
        return self._crc

    def close(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


class ComponentMetadata(Encoder):
    """COMPONENT_METADATA (397), on request: the general metadata's URI and CRC."""

    MSG_ID = M.MAVLINK_MSG_ID_COMPONENT_METADATA

    def build(self) -> Any:
        files = self.ctx.metadata
        if files is None:
            return None
        return M.MAVLink_component_metadata_message(self.ctx.boot_ms(), files.crc, files.uri.encode())


class ComponentInformation(Encoder):
    """COMPONENT_INFORMATION (395, deprecated; QGroundControl before 4.3 asks for it): the same URI."""

    MSG_ID = M.MAVLINK_MSG_ID_COMPONENT_INFORMATION

    def build(self) -> Any:
        files = self.ctx.metadata
        if files is None:
            return None
        return M.MAVLink_component_information_message(self.ctx.boot_ms(), files.crc, files.uri.encode(), 0, b"")


METADATA_ENCODERS: tuple[type[Encoder], ...] = (ComponentMetadata, ComponentInformation)
