"""The mission protocol's file: all three lists (mission, fence, rally) and the mission id as JSON,
written atomically after every change and read back at start-up (split from ``mission_proto``).

Writing: temp file + fsync + ``os.replace`` (:func:`mavfc.durable.write_atomic`), so the file is on
disk before the MISSION_ACK goes out and the previous copy is kept as ``.bak``. Reading: a missing,
unreadable or invalid file falls back to the last good copy; a bad list is skipped, never fatal.
Problems come back as text for the caller's STATUSTEXT.
"""

from __future__ import annotations

import json
import os
from typing import Any

from mavfc.durable import read_with_fallback, write_atomic
from mavfc.lib import mission_items as mi
from mavfc.lib import mission_validate as mv
from mavfc.lib.mission_items import RawItem

STORE_FORMAT = "mavfc-mission"
STORE_VERSION = 1
TYPE_KEYS = {mi.MISSION: "mission", mi.FENCE: "fence", mi.RALLY: "rally"}


def save(path: str | os.PathLike[str], mission_id: int, lists: dict[int, tuple[RawItem, ...]]) -> str:
    """Write the lists; '' on success, else what went wrong."""
    data = {"format": STORE_FORMAT, "version": STORE_VERSION, "mission_id": mission_id,
            **{key: [mi.item_to_json(it) for it in lists[t]] for t, key in TYPE_KEYS.items()}}
    try:
        write_atomic(path, json.dumps(data, indent=1, allow_nan=False).encode())
    except (OSError, ValueError) as exc:
        return f"Mission storage: cannot write {path}: {exc}"
    return ""


def load(path: str | os.PathLike[str]) -> tuple[dict[int, tuple[RawItem, ...]], int, list[str]]:
    """(the valid lists found, the mission id, problems to report). Lists not found are absent."""

    def parse(text: str) -> dict[str, Any]:
        data = json.loads(text)  # a truncated file is not valid JSON
        if not isinstance(data, dict) or data.get("format") != STORE_FORMAT:
            raise ValueError("not a mavfc mission file")
        return data

    problems: list[str] = []
    data, problem = read_with_fallback(path, parse)
    if problem:
        problems.append(f"Mission storage: {problem}")
    if data is None:
        return {}, 0, problems
    lists: dict[int, tuple[RawItem, ...]] = {}
    for t, key in TYPE_KEYS.items():
        try:
            items = tuple(mi.item_from_json(d) for d in data.get(key, []))
        except (ValueError, TypeError) as exc:
            problems.append(f"Mission storage: bad {key} list skipped: {exc}")
            continue
        r, bad = mv.validate_list(items, t)
        if r:
            problems.append(f"Mission storage: {key} list skipped: item {bad}: {mv.describe(r)}")
            continue
        lists[t] = items
    mid = data.get("mission_id", 0)
    mid = mid if isinstance(mid, int) and not isinstance(mid, bool) and mid >= 0 else 0
    return lists, mid, problems
