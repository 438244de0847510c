"""Build step for the MAVLink dialect: run pymavlink's mavgen on ``dialects/mavfc.xml`` and
byte-compile the result.

Why a separate module that imports only the standard library (and pymavlink's generator, lazily):
``setup.py`` loads this file by path while building a wheel or an editable install, before the
``mavfc`` package is importable, and ``mavfc.mavlink_dialect`` uses it only in a source checkout.
An installed mavfc never runs any of this: its wheel already holds the generated module, and pip
byte-compiles it at install time, so an import on a read-only Pi image writes nothing and compiles
nothing (compiling the 1.8 MB source costs ~75 MB of RSS).

The generated module's first line records a digest of everything it was generated from (the XML
files, the pymavlink version, the wire protocol and :data:`GENERATOR_REVISION`), so a source
checkout can tell a stale module from a current one without running mavgen.

Run as a script to (re)generate by hand: ``python mavfc/mavlink_dialect/build.py [OUT_DIR]``.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import os
import py_compile
import re
import shutil
import sys
import tempfile
from importlib import metadata
from pathlib import Path

WIRE_PROTOCOL = "2.0"
DIALECT_NAME = "mavfc"
MODULE_NAME = "mavfc_v20"
GENERATED_DIR = "_generated"
# Bump when the way we generate changes (options, post-processing) so old outputs are not reused.
GENERATOR_REVISION = "2"
HEADER_PREFIX = "# mavfc dialect source hash: "

_INCLUDE_RE = re.compile(r"<include>\s*([^<\s]+)\s*</include>")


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


def source_hash(root_xml: Path) -> str:
    """A digest of everything the generated code depends on: the XML files (by name and content),
    the pymavlink version (the generator), the wire protocol and our generator revision."""
    h = hashlib.sha256()
    for f in sorted(xml_files(root_xml), key=lambda p: p.name):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    try:
        pv = metadata.version("pymavlink")
    except metadata.PackageNotFoundError:  # pragma: no cover - vendored pymavlink
        pv = "unknown"
    h.update(f"pymavlink={pv};wire={WIRE_PROTOCOL};rev={GENERATOR_REVISION}".encode())
    return h.hexdigest()[:16]


def recorded_hash(module: Path) -> str | None:
    """The digest written on the generated module's first line, or None (missing / not ours)."""
    try:
        with module.open(encoding="utf-8") as f:
            first = f.readline()
    except OSError:
        return None
    return first[len(HEADER_PREFIX):].strip() if first.startswith(HEADER_PREFIX) else None


def generate(out_dir: str | os.PathLike[str], root_xml: str | os.PathLike[str],
             compile_bytecode: bool = True) -> Path:
    """Run mavgen (Python3, wire protocol 2.0) on ``root_xml`` and write ``<out_dir>/mavfc_v20.py``.

    The output is byte-for-byte deterministic for the same XML and pymavlink version, and written
    atomically (temp file + rename) so a concurrent reader never sees half a module. With
    ``compile_bytecode`` the ``__pycache__`` entry for the running interpreter is written too
    (explicitly, because ``PYTHONDONTWRITEBYTECODE`` would stop the import system from doing it).
    """
    from pymavlink.generator import mavgen  # deferred: only needed when (re)generating

    root = Path(root_xml)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    digest = source_hash(root)
    # mavgen names the dialect after the output basename, so generate under that basename in a
    # private temp folder on the same filesystem, then rename into place.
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
        body = (tmp / f"{DIALECT_NAME}.py").read_text(encoding="utf-8")
        staged = tmp / f"{MODULE_NAME}.py"
        staged.write_text(f"{HEADER_PREFIX}{digest}\n{body}", encoding="utf-8")
        target = out / f"{MODULE_NAME}.py"
        os.replace(staged, target)
        for legacy in out.glob(f"{MODULE_NAME}_*.py"):  # hash-named outputs of the first-import scheme
            with contextlib.suppress(OSError):
                legacy.unlink()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if compile_bytecode:
        byte_compile(target)
    return target


def byte_compile(module: Path) -> Path:
    """Write the module's ``__pycache__`` entry for this interpreter (atomic, like the import
    system's own), so the next import loads bytecode instead of compiling the source."""
    cfile = Path(importlib.util.cache_from_source(str(module)))
    py_compile.compile(str(module), cfile=str(cfile), doraise=True)
    return cfile


def ensure_current(out_dir: Path, root_xml: Path) -> Path:
    """For a source checkout: the generated module for the current XML, (re)generated only when it
    is missing or stale, and its bytecode written when missing. Returns the module's path."""
    target = out_dir / f"{MODULE_NAME}.py"
    if recorded_hash(target) != source_hash(root_xml):
        return generate(out_dir, root_xml)
    if not Path(importlib.util.cache_from_source(str(target))).is_file():
        byte_compile(target)
    return target


def main(argv: list[str] | None = None) -> int:
    """``python mavfc/mavlink_dialect/build.py [OUT_DIR]``: regenerate the dialect of this checkout."""
    args = sys.argv[1:] if argv is None else argv
    here = Path(__file__).resolve().parent
    out = Path(args[0]) if args else here / GENERATED_DIR
    path = generate(out, here.parent.parent / "dialects" / f"{DIALECT_NAME}.xml")
    print(f"generated {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
