"""Reading a ULog for a ground tool: one place where a missing file, a file that is not a ULog, or
a log without the topics a tool needs becomes a clear ``GcsError`` (exit 1) instead of a traceback."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


def read_or_fail(path: str | Path, read: Callable[[Path], T], missing_hint: str = "") -> T:
    """``read(path)``, with every way the file can be unreadable turned into a GcsError."""
    from gcs_tools.link import GcsError

    log = Path(path)
    if not log.is_file():
        raise GcsError(f"{log}: no such file{missing_hint}")
    try:
        from pyulog.exceptions import ULogException
    except ImportError:  # pyulog missing: the reader says so with its own GcsError
        ULogException = ValueError  # noqa: N806
    try:
        return read(log)
    except (ULogException, ValueError, OSError, KeyError, IndexError) as exc:
        raise GcsError(f"{log}: cannot read it as a ULog: {exc}") from None
