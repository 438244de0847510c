"""Files that survive a power cut: written whole or not at all, on disk before anyone is told.

``write_atomic`` writes a temporary file, flushes it (``fsync``), keeps the current file as
``<name>.bak`` (the last good copy), renames the new one into place and flushes the directory,
so the renames themselves are on disk too. After it returns, the data survives a power cut; the
caller acknowledges only then (PARAM_VALUE, MISSION_ACK).

``read_with_fallback`` parses the file and, if it is missing its end, corrupt or refused by the
parser, the ``.bak`` copy; it says which, so the vehicle can tell its user (STATUSTEXT). It never
raises for bad content: a bad file must not stop the vehicle from booting.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


def backup_path(path: Path) -> Path:
    return path.with_name(path.name + ".bak")


def fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike[str], data: bytes, mode: int = 0o644) -> None:
    """Replace ``path`` with ``data`` durably, keeping the previous version as ``.bak``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        if path.exists():
            os.replace(path, backup_path(path))  # a crash right here: .bak is the last good copy
        os.replace(tmp, path)
        fsync_dir(path.parent)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_with_fallback(path: str | os.PathLike[str], parse: Callable[[str], T]) -> tuple[T | None, str]:
    """``(parse(text), problem)`` from ``path``, or from its ``.bak`` when ``path`` is unusable.

    ``parse`` raises ``ValueError`` for content it refuses. ``problem`` is "" when ``path`` was
    fine; otherwise it says what happened, for the user. ``(None, problem)`` when neither copy is
    usable; ``(None, "")`` when there is no file at all (a first boot)."""
    path = Path(path)
    bak = backup_path(path)
    why = ""
    if path.exists():
        try:
            return parse(path.read_text()), ""
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            why = f"{path.name} unreadable ({exc})"[:120]
    elif not bak.exists():
        return None, ""
    else:
        why = f"{path.name} missing"
    if bak.exists():
        try:
            return parse(bak.read_text()), f"{why}: using the last good copy"
        except (OSError, ValueError, UnicodeDecodeError):
            pass
    return None, f"{why}: no good copy, defaults used"
