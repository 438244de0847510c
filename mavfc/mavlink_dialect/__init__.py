"""The mavfc MAVLink dialect, generated from ``dialects/mavfc.xml`` with pymavlink's mavgen.

Why generate instead of importing ``pymavlink.dialects.v20.common``: the bundled common lacks
messages QGroundControl asks for (PROTOCOL_VERSION), and the XML we fly with must be pinned in
this repository rather than follow whatever pymavlink version is installed.

Why at build time: the generated module is ~1.8 MB of Python. Generating or compiling it when the
autopilot starts costs ~75 MB of RSS and a write into site-packages or $HOME, which fails on a
read-only Pi image. So the package build (``setup.py``'s ``build_py``, which ``pip install .``,
``pip wheel .`` and ``pip install -e .`` all run) writes ``_generated/mavfc_v20.py``, and pip
byte-compiles it at install time: an installed mavfc imports bytecode and writes nothing.

In a source checkout (the package sits beside ``dialects/`` and ``pyproject.toml``, as with an
editable install or ``PYTHONPATH=.``) the import also checks the digest recorded in the generated
module against the XML and regenerates it into the checkout when missing or stale, so editing the
XML or pulling a new one needs no manual step. See ``build.py``.

Usage: ``from mavfc.mavlink_dialect import mavlink`` then ``mavlink.MAVLink(...)``,
``mavlink.MAVLINK_MSG_ID_HEARTBEAT`` and so on. No ``MAVLINK_DIALECT`` / ``MAVLINK20`` environment
variables are involved.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

WIRE_PROTOCOL = "2.0"
DIALECT_NAME = "mavfc"
MODULE_NAME = "mavfc_v20"  # keep equal to build.MODULE_NAME (build.py is not imported when installed)

_HERE = Path(__file__).resolve().parent
_MODULE = _HERE / "_generated" / f"{MODULE_NAME}.py"
_REGENERATE = "python mavfc/mavlink_dialect/build.py (or pip install -e .) in the source checkout"


def checkout_dialects() -> Path | None:
    """The ``dialects/`` folder when this package runs from a source checkout, else None."""
    root = _HERE.parent.parent
    d = root / "dialects"
    if (d / f"{DIALECT_NAME}.xml").is_file() and (root / "pyproject.toml").is_file():
        return d
    return None


def dialect_dir() -> Path:
    """Where ``mavfc.xml`` and its pinned includes live (source checkouts only: an installed
    package carries the generated module, not the XML)."""
    d = checkout_dialects()
    if d is None:
        raise FileNotFoundError(f"no dialects/ folder beside {_HERE.parent} (not a source checkout)")
    return d


def module_path() -> Path:
    """The generated module this process loads (brought up to date first in a source checkout)."""
    d = checkout_dialects()
    if d is not None:
        from mavfc.mavlink_dialect import build

        try:
            return build.ensure_current(_MODULE.parent, d / f"{DIALECT_NAME}.xml")
        except (OSError, RuntimeError) as exc:
            raise ImportError(f"cannot generate the MAVLink dialect into {_MODULE.parent}: {exc}; "
                              f"run {_REGENERATE}") from exc
    if not _MODULE.is_file():
        raise ImportError(f"the generated MAVLink dialect {_MODULE} is missing from this install: it is "
                          "written when the package is built; reinstall mavfc (pip install --force-reinstall "
                          f"--no-deps mavfc) or, in a source checkout, run {_REGENERATE}")
    return _MODULE


def load() -> ModuleType:
    """Import the generated dialect module (bytecode from ``__pycache__`` when present)."""
    modname = f"{__name__}.{MODULE_NAME}"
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

__all__ = ["mavlink", "load", "module_path", "dialect_dir", "checkout_dialects", "WIRE_PROTOCOL"]
