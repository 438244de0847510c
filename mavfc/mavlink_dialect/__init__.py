"""The mavfc MAVLink dialect, generated from ``dialects/mavfc.xml`` with pymavlink's mavgen.

Why generate instead of importing ``pymavlink.dialects.v20.common``: the bundled common lacks
messages QGroundControl asks for (PROTOCOL_VERSION), and the XML we fly with must be pinned in
this repository rather than follow whatever pymavlink version is installed.

Why at first import rather than committed: the generated module is a ~1.8 MB build artefact
(pymavlink itself treats it so). It is written to ``_generated/`` beside this file, named after a
hash of the XML files, the pymavlink version and the wire protocol, so a changed XML or a new
pymavlink regenerates it and two processes generating at once cannot see a half-written file
(temp file + atomic rename). When the package directory is read-only (system install) the module
goes to the user cache directory instead.

Usage: ``from mavfc.mavlink_dialect import mavlink`` then ``mavlink.MAVLink(...)``,
``mavlink.MAVLINK_MSG_ID_HEARTBEAT`` and so on. The dialect module is imported explicitly; no
``MAVLINK_DIALECT`` / ``MAVLINK20`` environment variables are involved.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import os
import re
import shutil
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from types import ModuleType

WIRE_PROTOCOL = "2.0"
DIALECT_NAME = "mavfc"
# Bump when the way we generate changes (options, post-processing) so old outputs are not reused.
_GENERATOR_REVISION = "1"

_HERE = Path(__file__).resolve().parent
_INCLUDE_RE = re.compile(r"<include>\s*([^<\s]+)\s*</include>")


def dialect_dir() -> Path:
    """Where ``mavfc.xml`` and its pinned includes live.

    Packaged copy first (``mavfc/mavlink_dialect/xml/``, for a non-editable install that ships the
    XML as package data), then the repository's ``dialects/`` folder (source checkout / editable).
    """
    for cand in (_HERE / "xml", _HERE.parent.parent / "dialects"):
        if (cand / f"{DIALECT_NAME}.xml").is_file():
            return cand
    raise FileNotFoundError(
        f"{DIALECT_NAME}.xml not found in {_HERE / 'xml'} or {_HERE.parent.parent / 'dialects'}")


def xml_files(root_xml: Path) -> list[Path]:
    """The root XML and every file it includes, transitively (mavgen resolves includes relative to
    the including file's folder, so we do too)."""
    seen: dict[Path, None] = {}
    todo = [root_xml.resolve()]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen[f] = None
        for inc in _INCLUDE_RE.findall(f.read_text(encoding="utf-8")):
            todo.append((f.parent / inc).resolve())
    return list(seen)


def source_hash(root_xml: Path | None = None) -> str:
    """A digest of everything the generated code depends on: the XML files (by name and content),
    the pymavlink version (the generator), the wire protocol and our generator revision."""
    root = root_xml if root_xml is not None else dialect_dir() / f"{DIALECT_NAME}.xml"
    h = hashlib.sha256()
    for f in sorted(xml_files(root), key=lambda p: p.name):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    try:
        pv = metadata.version("pymavlink")
    except metadata.PackageNotFoundError:  # pragma: no cover - vendored pymavlink
        pv = "unknown"
    h.update(f"pymavlink={pv};wire={WIRE_PROTOCOL};rev={_GENERATOR_REVISION}".encode())
    return h.hexdigest()[:16]


def generate(out_dir: str | os.PathLike[str], root_xml: str | os.PathLike[str] | None = None,
             module_name: str = DIALECT_NAME) -> Path:
    """Run mavgen (Python3, wire protocol 2.0) on the dialect and write ``<out_dir>/<module_name>.py``.

    For the ``mavfc`` CLI and for build steps. The output is written atomically and is byte-for-byte
    deterministic for the same XML and pymavlink version. Returns the path of the module.
    """
    from pymavlink.generator import mavgen  # deferred: only needed when (re)generating

    root = Path(root_xml) if root_xml is not None else dialect_dir() / f"{DIALECT_NAME}.xml"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # mavgen names the dialect after the output basename, so generate under the final basename in
    # a private temp folder on the same filesystem, then rename into place.
    tmp = Path(tempfile.mkdtemp(prefix=".mavgen-", dir=out))
    try:
        opts = mavgen.Opts(str(tmp / DIALECT_NAME), wire_protocol=WIRE_PROTOCOL, language="Python3",
                           validate=False)
        log = io.StringIO()
        try:
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                ok = mavgen.mavgen(opts, [str(root)])
        except SystemExit as exc:  # mavgen calls exit() on some XML errors
            raise RuntimeError(f"mavgen failed on {root}:\n{log.getvalue()}") from exc
        if not ok:
            raise RuntimeError(f"mavgen failed on {root}:\n{log.getvalue()}")
        target = out / f"{module_name}.py"
        os.replace(tmp / f"{DIALECT_NAME}.py", target)
        return target
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _cache_dirs() -> list[Path]:
    dirs = [_HERE / "_generated"]
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    dirs.append(Path(base) / "mavfc" / "mavlink_dialect")
    return dirs


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(d, os.W_OK)


def module_path() -> Path:
    """The generated module for the current XML, generating it if it is missing or stale."""
    digest = source_hash()
    name = f"{DIALECT_NAME}_v20_{digest}"
    for d in _cache_dirs():
        if (d / f"{name}.py").is_file():
            return d / f"{name}.py"
    errors: list[str] = []
    for d in _cache_dirs():
        if not _writable(d):
            errors.append(f"{d}: not writable")
            continue
        try:
            path = generate(d, module_name=name)
        except OSError as exc:
            errors.append(f"{d}: {exc}")
            continue
        for old in d.glob(f"{DIALECT_NAME}_v20_*.py"):  # stale outputs of an older XML
            if old != path:
                with contextlib.suppress(OSError):
                    old.unlink()
        return path
    raise RuntimeError("cannot generate the MAVLink dialect: " + "; ".join(errors))


def load() -> ModuleType:
    """Import the generated dialect module (generating it first when needed)."""
    modname = f"{__name__}.{DIALECT_NAME}_v20"
    mod = sys.modules.get(modname)
    if mod is not None:
        return mod
    path = module_path()
    spec = importlib.util.spec_from_file_location(modname, path)
    if spec is None or spec.loader is None:  # pragma: no cover
        raise ImportError(f"cannot load {path}")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[modname]
        raise
    return mod


mavlink = load()

__all__ = ["mavlink", "generate", "load", "module_path", "source_hash", "dialect_dir", "WIRE_PROTOCOL"]
