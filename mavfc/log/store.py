"""The logs on disk as the log-download protocol sees them: a stable, 0-based, contiguous list.

MAVSDK's LogFiles plugin refuses entries whose ``id >= num_logs`` and QGroundControl treats ids
as 0-based for a PX4 autopilot, so ids are the position in the sorted list of ``*.ulg`` files
under the log directory (oldest first: names are dates and times). An id therefore changes only
when logs are erased. The log being written is listed (with its size at listing time) but never
erased; the writer registers it in :data:`ACTIVE`.
"""

from __future__ import annotations

import contextlib
import re
from calendar import timegm
from dataclasses import dataclass
from pathlib import Path

# Files a LogWriter has open in this process (never erased while being written).
ACTIVE: set[Path] = set()

_DATE_DIR = re.compile(r"^(\d{4})-(\d{2})-(\d{2})$")
_TIME_NAME = re.compile(r"^(?:(\d{4})-(\d{2})-(\d{2})_)?(\d{2})_(\d{2})_(\d{2})(?:_\d+)?$")


@dataclass(frozen=True)
class LogEntry:
    id: int
    path: Path
    size: int
    time_utc: int  # s since 1970 (0 = unknown)


def time_utc_of(path: Path) -> int:
    """UTC seconds from ``YYYY-MM-DD/HH_MM_SS.ulg`` or ``YYYY-MM-DD_HH_MM_SS.ulg``, else 0."""
    m = _TIME_NAME.match(path.stem)
    if m is None:
        return 0
    y, mo, d, hh, mm, ss = m.groups()
    if y is None:
        dm = _DATE_DIR.match(path.parent.name)
        if dm is None:
            return 0
        y, mo, d = dm.groups()
    try:
        return timegm((int(y), int(mo), int(d), int(hh), int(mm), int(ss), 0, 0, 0))
    except (ValueError, OverflowError):
        return 0


class LogStore:
    def __init__(self, log_dir: Path | str) -> None:
        self.log_dir = Path(log_dir)

    def entries(self) -> list[LogEntry]:
        if not self.log_dir.is_dir():
            return []
        paths = sorted(self.log_dir.rglob("*.ulg"), key=lambda p: p.relative_to(self.log_dir).as_posix())
        out = []
        for p in paths:
            try:
                size = p.stat().st_size
            except OSError:
                continue
            out.append(LogEntry(len(out), p, size, time_utc_of(p)))
        return out

    def erase_all(self) -> int:
        """Delete every log except the one being written; empty date directories go too."""
        n = 0
        for e in self.entries():
            if e.path.resolve() in {a.resolve() for a in ACTIVE}:
                continue
            with contextlib.suppress(OSError):
                e.path.unlink()
                n += 1
        if self.log_dir.is_dir():
            for d in sorted(self.log_dir.iterdir()):
                if d.is_dir() and _DATE_DIR.match(d.name):
                    with contextlib.suppress(OSError):
                        d.rmdir()  # only if empty
        return n
