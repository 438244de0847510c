"""Typed, bounded, documented parameters (PX4 module.yaml / ArduPilot var_info, in Python).

Each module declares its ``Param``s beside its code. The registry owns the values, validates every
set (type, finiteness, range), gives each name a stable index for the MAVLink parameter protocol
(the sorted order of all names, so indices do not depend on module load order), persists values
to a file written atomically, and tells listeners when a value changes. Modules copy values into
their lib objects only on that event (PX4 ``parameters_updated()``), never per tick.

Names are at most 16 characters: that is MAVLink's ``param_id`` length.
"""

from __future__ import annotations

import math
import os
import zlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from mavfc.durable import read_with_fallback, write_atomic
from mavfc.param_decl import MAX_NAME_LEN, Param, axis_params

__all__ = ["FILE_HEADER", "MAX_NAME_LEN", "Param", "ParamRegistry", "SetResult", "axis_params",
           "register_profile"]

FILE_HEADER = "# mavfc parameters v2: NAME<TAB>VALUE, then '# end <count> <crc32>'"


@dataclass(frozen=True, slots=True)
class SetResult:
    ok: bool
    value: float
    reason: str = ""
    unsaved: bool = False  # refused because the store could not be written (not for the value itself)


Listener = Callable[[str, float], None]


class ParamRegistry:
    def __init__(self) -> None:
        self._decl: dict[str, Param] = {}
        self._values: dict[str, float] = {}
        self._sorted: list[str] = []
        self._index: dict[str, int] = {}
        self._listeners: list[Listener] = []
        self.instance = 0
        # When set, every accepted change is written here at once (atomically), so values survive
        # a restart or a power cut without a separate "save" step.
        self.autosave_path: Path | None = None

    # ------------------------------------------------------------------ declaration
    def declare(self, params: Iterable[Param]) -> None:
        for p in params:
            old = self._decl.get(p.name)
            if old is not None:
                if old != p:
                    raise ValueError(f"parameter {p.name} declared twice with different metadata")
                continue
            self._decl[p.name] = p
            self._values[p.name] = int(p.default) if p.is_int else float(p.default)
        self._sorted = sorted(self._decl)
        self._index = {n: i for i, n in enumerate(self._sorted)}

    def declaration(self, name: str) -> Param:
        return self._decl[name]

    def __contains__(self, name: object) -> bool:
        return name in self._decl

    def __len__(self) -> int:
        return len(self._sorted)

    def names(self) -> list[str]:
        """All names in stable index order."""
        return list(self._sorted)

    def index(self, name: str) -> int:
        return self._index[name]

    def name_at(self, index: int) -> str:
        return self._sorted[index]

    # ------------------------------------------------------------------ values
    def get(self, name: str) -> float:
        return self._values[name]

    __getitem__ = get

    def validate(self, name: str, value: float) -> SetResult:
        p = self._decl.get(name)
        if p is None:
            return SetResult(False, math.nan, f"unknown parameter {name}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            return SetResult(False, self._values[name], f"{name}: not a number")
        if not math.isfinite(v):
            return SetResult(False, self._values[name], f"{name}: value must be finite")
        if p.is_int:
            if v != int(v):
                return SetResult(False, self._values[name], f"{name}: integer parameter")
            v = int(v)
        if v < p.min or v > p.max:
            return SetResult(False, self._values[name], f"{name}: {v:g} outside [{p.min:g}, {p.max:g}]")
        return SetResult(True, v)

    def set(self, name: str, value: float, notify: bool = True) -> SetResult:
        """Validate, store and (with ``autosave_path``) save. On refusal the old value is kept and
        returned in the result; a value that cannot be saved (a read-only or full card) is refused
        too, and nothing changes: the caller's PARAM_VALUE must not promise what a reboot loses."""
        r = self.validate(name, value)
        if not r.ok:
            return r
        old = self._values[name]
        if old != r.value:
            self._values[name] = r.value
            self.instance += 1
            if notify:
                why = self._persist()
                if why:
                    self._values[name] = old
                    self.instance += 1
                    return SetResult(False, old, f"{name}: not saved ({why})", unsaved=True)
                self._tell(name, r.value)
        return r

    def set_many(self, values: Mapping[str, float]) -> list[SetResult]:
        """Set several values, save and notify once (used by profiles, file loads, calibration);
        if the save fails, none of them changes."""
        before = dict(self._values)
        results = [self.set(n, v, notify=False) for n, v in values.items()]
        if any(r.ok for r in results):
            why = self._persist()
            if why:
                self._values = before
                self.instance += 1
                return [SetResult(False, before[n], f"{n}: not saved ({why})", unsaved=True) if r.ok else r
                        for n, r in zip(values, results, strict=True)]
            self._tell("", math.nan)
        return results

    def reset_defaults(self) -> None:
        self.set_many({n: p.default for n, p in self._decl.items()})

    def on_change(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def _persist(self) -> str:
        """Save to ``autosave_path`` if set; '' when done (or nothing to do), else why not."""
        if self.autosave_path is None:
            return ""
        try:
            self.save(self.autosave_path)
        except OSError as exc:
            return exc.strerror or str(exc)
        return ""

    def _tell(self, name: str, value: float) -> None:
        for cb in self._listeners:
            cb(name, value)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str], only_changed: bool = True) -> None:
        """Write ``NAME<TAB>VALUE`` lines durably (:func:`mavfc.durable.write_atomic`: on disk,
        directory included, before this returns, with the previous file kept as ``.bak``). The last
        line carries the count and a CRC-32, so a truncated or damaged file is recognised at boot."""
        lines = []
        for n in self._sorted:
            v = self._values[n]
            if only_changed and v == self._decl[n].default:
                continue
            lines.append(f"{n}\t{v!r}")
        body = "\n".join(lines)
        crc = zlib.crc32(body.encode())
        text = f"{FILE_HEADER}\n" + (body + "\n" if body else "") + f"# end {len(lines)} {crc:08x}\n"
        write_atomic(path, text.encode())

    def _parse_file(self, text: str) -> tuple[dict[str, float], list[str]]:
        """Values and per-line problems; ``ValueError`` for a file that is not whole."""
        rows = text.splitlines()
        if rows and rows[0].strip() == FILE_HEADER:
            end = rows[-1].split() if len(rows) > 1 else []
            body = rows[1:-1]
            if len(end) != 4 or end[:2] != ["#", "end"]:
                raise ValueError("no end line (truncated)")
            if int(end[2]) != len(body) or int(end[3], 16) != zlib.crc32("\n".join(body).encode()):
                raise ValueError("checksum mismatch")
        else:
            body = rows  # a file from before the end line: taken as it is
        problems: list[str] = []
        values: dict[str, float] = {}
        for lineno, line in enumerate(body, 2):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) != 2:
                problems.append(f"line {lineno}: expected NAME VALUE")
                continue
            name, raw = parts
            r = self.validate(name, raw)
            if r.ok:
                values[name] = r.value
            else:
                problems.append(f"line {lineno}: {r.reason}")
        return values, problems

    def load(self, path: str | os.PathLike[str]) -> list[str]:
        """Load a file written by :meth:`save`. Unknown or invalid entries are skipped and reported;
        a truncated or corrupt file falls back to the last good copy (``.bak``), reported too.
        Never fatal: a bad file must not stop the vehicle from booting."""
        got, problem = read_with_fallback(path, self._parse_file)
        problems = [f"parameters: {problem}"] if problem else []
        if got is None:
            return problems
        values, line_problems = got
        self.set_many(values)
        return problems + line_problems


# Named gain sets. A profile only lists what differs from the declared defaults (which are "default").
PROFILES: dict[str, dict[str, float]] = {}


def register_profile(name: str, values: Mapping[str, float]) -> None:
    PROFILES.setdefault(name, {}).update(values)
