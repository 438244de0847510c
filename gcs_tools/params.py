"""``params``: dump, load, diff and set the vehicle's parameters.

    python -m gcs_tools params dump vehicle.txt            # NAME VALUE lines, '#' comments: edit by hand
    python -m gcs_tools params dump vehicle.params         # QGroundControl's tab-separated .params
    python -m gcs_tools params diff vehicle.txt            # the file against the vehicle
    python -m gcs_tools params diff old.params new.txt     # two files
    python -m gcs_tools params load vehicle.txt            # set what differs; report refusals
    python -m gcs_tools params set MC_ROLLRATE_P 0.16
    python -m gcs_tools params get MC_ROLLRATE_P

Integers travel bytewise in PARAM_VALUE's float (PX4's encoding, which QGroundControl and MAVSDK
use), so INT32 values keep every bit. A set is confirmed by the vehicle's PARAM_VALUE echo; a
vehicle that refuses a value (out of range) echoes the old one, which is reported, not hidden.
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
import time
from pathlib import Path

from gcs_tools.link import GcsError, M, Progress, Vehicle


def needs_vehicle(a: argparse.Namespace) -> bool:
    """Everything but a diff of two files talks to the vehicle."""
    return not (a.verb == "diff" and a.file2)


INT_TYPES = {M.MAV_PARAM_TYPE_UINT8, M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_UINT16, M.MAV_PARAM_TYPE_INT16,
             M.MAV_PARAM_TYPE_UINT32, M.MAV_PARAM_TYPE_INT32}
TYPE_NAMES = {M.MAV_PARAM_TYPE_INT32: "INT32", M.MAV_PARAM_TYPE_REAL32: "FLOAT", M.MAV_PARAM_TYPE_UINT8: "UINT8",
              M.MAV_PARAM_TYPE_INT8: "INT8", M.MAV_PARAM_TYPE_UINT16: "UINT16", M.MAV_PARAM_TYPE_INT16: "INT16",
              M.MAV_PARAM_TYPE_UINT32: "UINT32"}

Params = dict[str, tuple[float, int]]  # name -> (value, MAV_PARAM_TYPE)


def decode(value: float, ptype: int) -> float:
    """PARAM_VALUE.param_value in natural units (bytewise ints, as PX4 sends them)."""
    if ptype in INT_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", value))[0])
    return float(value)


def encode(value: float, ptype: int) -> float:
    if ptype in INT_TYPES:
        if value != int(value):
            raise GcsError(f"{value:g} is not an integer, and this parameter is {TYPE_NAMES.get(ptype, ptype)}")
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def _name(m: object) -> str:
    return str(m.param_id).rstrip("\x00")  # type: ignore[attr-defined]


def fetch_all(v: Vehicle) -> Params:
    """PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for whatever the stream missed."""
    v.mav.param_request_list_send(v.sysid, 1)
    got: dict[int, tuple[str, float, int]] = {}
    count: int | None = None
    progress: Progress | None = None
    quiet_since = time.monotonic()
    while count is None or len(got) < count:
        m = v.recv("PARAM_VALUE", 0.3)
        if m is not None:
            quiet_since = time.monotonic()
            if count is None:
                count = m.param_count
                progress = Progress("reading parameters", count)
            if 0 <= m.param_index < count:
                got[m.param_index] = (_name(m), decode(m.param_value, m.param_type), m.param_type)
                assert progress is not None
                progress.update(len(got))
            continue
        if time.monotonic() - quiet_since > 10.0:
            raise GcsError(f"parameter download stalled at {len(got)}/{count or '?'} (link lost? try again)")
        if count is None:
            v.mav.param_request_list_send(v.sysid, 1)
        else:
            for idx in [i for i in range(count) if i not in got][:20]:
                v.mav.param_request_read_send(v.sysid, 1, b"", idx)
    return {name: (value, ptype) for name, value, ptype in got.values()}


def read_one(v: Vehicle, name: str) -> tuple[float, int]:
    for _ in range(3):
        v.mav.param_request_read_send(v.sysid, 1, name.encode(), -1)
        m = v.recv(["PARAM_VALUE", "PARAM_ERROR"], 1.0, cond=lambda m: _name(m) == name)
        if m is not None and m.get_type() == "PARAM_VALUE":
            return decode(m.param_value, m.param_type), m.param_type
        if m is not None:
            break
    raise GcsError(f"the vehicle has no parameter {name} (check the spelling; `params dump` lists them all)")


def set_one(v: Vehicle, name: str, value: float) -> bool:
    """Set and confirm; prints the outcome. Returns False if the vehicle kept another value."""
    old, ptype = read_one(v, name)
    if not math.isfinite(value):
        raise GcsError(f"{name}: {value} is not a number the vehicle can take")
    wire = encode(value, ptype)
    for _ in range(3):
        v.mav.param_set_send(v.sysid, 1, name.encode(), wire, ptype)
        m = v.recv(["PARAM_VALUE", "PARAM_ERROR"], 1.0, cond=lambda m: _name(m) == name)
        if m is not None:
            break
    else:
        raise GcsError(f"{name}: no answer from the vehicle to PARAM_SET")
    now = decode(m.param_value, m.param_type) if m.get_type() == "PARAM_VALUE" else old
    ok = _close(now, value, ptype)
    if ok:
        print(f"{name}: {_fmt(old, ptype)} -> {_fmt(now, ptype)}")
    else:
        print(f"{name}: refused {_fmt(value, ptype)}; the vehicle kept {_fmt(now, ptype)} (out of its range? "
              f"`mavfc params` lists the ranges)")
    return ok


def _close(a: float, b: float, ptype: int) -> bool:
    if ptype in INT_TYPES:
        return a == b
    return a == _f32(b) or abs(a - b) <= 1e-6 * max(1.0, abs(b))


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _fmt(value: float, ptype: int) -> str:
    """Ints as ints; floats in the fewest digits that give the same float32 (0.3, not 0.300000012)."""
    if ptype in INT_TYPES:
        return str(int(value))
    if not math.isfinite(value):
        return str(value)
    target = _f32(value)
    for digits in range(1, 10):
        text = repr(float(f"{value:.{digits}g}"))  # repr: 80.0, not 8e+01
        if _f32(float(text)) == target:
            return text[:-2] if text.endswith(".0") else text
    return repr(value)


# --------------------------------------------------------------------------- files
def write_file(params: Params, path: str | Path, sysid: int = 1, compid: int = 1) -> None:
    p = Path(path)
    names = sorted(params)
    if p.suffix.lower() == ".params":  # QGroundControl
        lines = [f"# Onboard parameters for Vehicle {sysid}", "#", "# Vehicle-Id Component-Id Name Value Type"]
        lines += [f"{sysid}\t{compid}\t{n}\t{_qgc_value(*params[n])}\t{params[n][1]}" for n in names]
    else:
        lines = ["# mavfc parameters: NAME VALUE per line; '#' starts a comment; the type is a comment",
                 "# (the vehicle's own type is used on load). Edit values, delete lines you do not want to set."]
        width = max((len(n) for n in names), default=0)
        lines += [f"{n:<{width}}  {_fmt(*params[n]):<14}  # {TYPE_NAMES.get(params[n][1], params[n][1])}"
                  for n in names]
    p.write_text("\n".join(lines) + "\n")


def _qgc_value(value: float, ptype: int) -> str:
    return str(int(value)) if ptype in INT_TYPES else f"{value:.18f}"


def read_file(path: str | Path) -> dict[str, tuple[float, int | None, str]]:
    """name -> (value, type or None, where). Both formats; QGC's is told by its 5 tab-separated fields."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise GcsError(f"cannot read {p}: {exc.strerror}") from None
    out: dict[str, tuple[float, int | None, str]] = {}
    for n, line in enumerate(text.splitlines(), 1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        where = f"{p.name}: line {n}"
        fields = body.split("\t") if body.count("\t") == 4 else body.split()
        ptype: int | None = None
        if len(fields) == 5:  # QGC: vehicle id, component id, name, value, type
            _, _, name, value_text, type_text = fields
            try:
                ptype = int(type_text)
            except ValueError:
                raise GcsError(f"{where}: the type column must be a MAV_PARAM_TYPE number, got {type_text!r}") from None
        elif len(fields) == 2:
            name, value_text = fields
        else:
            raise GcsError(f"{where}: expected 'NAME VALUE' (or QGC's 'vehicle component NAME VALUE TYPE'), "
                           f"got {len(fields)} fields")
        if len(name) > 16:
            raise GcsError(f"{where}: parameter names have at most 16 characters, {name!r} has {len(name)}")
        try:
            value = float(value_text)
        except ValueError:
            raise GcsError(f"{where}: {name}: {value_text!r} is not a number") from None
        if name in out:
            raise GcsError(f"{where}: {name} is set twice (first at {out[name][2]})")
        out[name] = (value, ptype, where)
    return out


def _any(value: float) -> str:
    """A value whose type is not known (from a file): integers as integers, else as a float32."""
    return str(int(value)) if math.isfinite(value) and value == int(value) else _fmt(value, M.MAV_PARAM_TYPE_REAL32)


def diff(a: dict[str, float], b: dict[str, float], a_name: str, b_name: str) -> list[str]:
    lines = []
    for name in sorted(set(a) | set(b)):
        if name not in b:
            lines.append(f"{name:<16}  {_any(a[name]):<14}  (not in {b_name})")
        elif name not in a:
            lines.append(f"{name:<16}  {'(not in ' + a_name + ')':<14}  {_any(b[name])}")
        elif not (a[name] == b[name] or abs(a[name] - b[name]) <= 1e-6 * max(1.0, abs(b[name]))):
            lines.append(f"{name:<16}  {_any(a[name]):<14}  {_any(b[name])}")
    return lines


def _print_diff(file: str, right_name: str, right: dict[str, float]) -> int:
    """Print the differences; exit status 0 either way (a diff is information, not a failure)."""
    left = {n: val for n, (val, _, _) in read_file(file).items()}
    lines = diff(left, right, file, right_name)
    print(f"{'name':<16}  {file:<14}  {right_name}")
    print("\n".join(lines) if lines else "(no differences)")
    return 0


def add_arguments(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest="verb", required=True, metavar="VERB")
    p = sub.add_parser("dump", help="write every parameter to FILE (.params = QGC format)")
    p.add_argument("file", nargs="?", help="default: print to the terminal")
    p = sub.add_parser("load", help="set every parameter in FILE that differs on the vehicle")
    p.add_argument("file")
    p = sub.add_parser("diff", help="FILE against the vehicle, or FILE against FILE2")
    p.add_argument("file")
    p.add_argument("file2", nargs="?")
    p = sub.add_parser("set", help="set NAME to VALUE")
    p.add_argument("name")
    p.add_argument("value", type=float)
    p = sub.add_parser("get", help="print one parameter")
    p.add_argument("name")


def run(a: argparse.Namespace, v: Vehicle | None) -> int:
    if a.verb == "diff" and a.file2:
        return _print_diff(a.file, a.file2, {n: val for n, (val, _, _) in read_file(a.file2).items()})
    assert v is not None
    if a.verb == "dump":
        params = fetch_all(v)
        if a.file:
            write_file(params, a.file, v.sysid)
            print(f"wrote {len(params)} parameters to {a.file}")
        else:
            for n in sorted(params):
                print(f"{n:<16}  {_fmt(*params[n])}")
        return 0
    if a.verb == "get":
        value, ptype = read_one(v, a.name)
        print(f"{a.name} = {_fmt(value, ptype)} ({TYPE_NAMES.get(ptype, ptype)})")
        return 0
    if a.verb == "set":
        return 0 if set_one(v, a.name, a.value) else 1
    if a.verb == "diff":
        return _print_diff(a.file, "vehicle", {n: val for n, (val, _) in fetch_all(v).items()})
    if a.verb == "load":
        wanted = read_file(a.file)
        have = fetch_all(v)
        unknown = [n for n in wanted if n not in have]
        for n in unknown:
            print(f"{wanted[n][2]}: the vehicle has no parameter {n}: skipped", file=sys.stderr)
        refused = 0
        changed = 0
        for n, (value, _, _) in wanted.items():
            if n in have and not _close(have[n][0], value, have[n][1]):
                changed += 1
                refused += not set_one(v, n, value)
        print(f"{a.file}: {len(wanted)} parameters, {changed} differed, {changed - refused} set, {refused} refused, "
              f"{len(unknown)} unknown")
        return 0 if not refused and not unknown else 1
    raise GcsError(f"unknown verb {a.verb}")
