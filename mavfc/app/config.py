"""``mavfc run --config FILE.toml``: one file for the vehicle, its hardware and its links.

Tables: ``[vehicle]`` (sysid, rate_hz, state_dir, param_file, log_dir), ``[params]`` (parameter
values for the site, applied before the parameter file so a change from QGroundControl still
wins), the hardware tables ``[imu] [baro] [mag] [gps] [rangefinder] [pwm]`` (the fields of
:mod:`mavfc.hal.config`; ``[baro]``, ``[mag]``, ``[gps]`` and ``[rangefinder]`` exist only if present)
and any number of ``[[link]]`` (``type = "udp"`` with ``bind`` and ``remote``, or
``type = "serial"`` with ``device`` and ``baud``).

Why so strict: a typo in a hardware file (``adress = 0x69``) silently ignored flies with the
wrong wiring. Every key is known or refused, and every error names the file, the table, the key
and what was expected (:class:`ConfigError`; ``mavfc run`` prints it and exits 2). Relative
paths are relative to the file's directory, so a systemd unit need not set a working directory.

TOML is read with ``tomllib`` (Python >= 3.11). On 3.10 ``mavfc run --config`` refuses with a
message saying so rather than pulling in a dependency for one file format.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavfc.hal.config import (
    BaroConfig,
    GpsConfig,
    HardwareConfig,
    ImuConfig,
    MagConfig,
    PwmConfig,
    RangefinderConfig,
)
from mavfc.lib.board_rotation import ROTATIONS_DEG
from mavfc.modules.mavlink.config import LinkSpec, SerialLinkSpec, UdpLinkSpec

try:  # Python >= 3.11 (Raspberry Pi OS Bookworm has 3.11)
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10: no TOML reader in the standard library
    _toml = None  # type: ignore[assignment]


class ConfigError(ValueError):
    """A refused configuration; the message is ready to print."""


class _Expected(Exception):
    def __init__(self, what: str) -> None:
        self.what = what


Check = Callable[[Any], Any]

# --------------------------------------------------------------------------- value checks


def _integer(lo: int, hi: int, *, hex_range: bool = False) -> Check:
    what = f"an integer {lo:#04x}..{hi:#04x}" if hex_range else f"an integer {lo}..{hi}"

    def check(v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise _Expected(what)
        return v

    return check


def _one_of(*choices: Any, as_hex: bool = False) -> Check:
    what = "one of " + ", ".join(repr(c) if isinstance(c, str) else f"{c:#04x}" if as_hex else str(c)
                                 for c in choices)

    def check(v: Any) -> Any:
        if isinstance(v, bool) or v not in choices or type(v) is not type(choices[0]):
            raise _Expected(what)
        return v

    return check


def _number(lo: float, hi: float) -> Check:
    def check(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo <= v <= hi):
            raise _Expected(f"a number {lo:g}..{hi:g}")
        return float(v)

    return check


def _boolean(v: Any) -> bool:
    if not isinstance(v, bool):
        raise _Expected("true or false")
    return v


def _text(v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise _Expected("a non-empty string")
    return v


def _channels(v: Any) -> tuple[int, ...]:
    what = "a list of 4 distinct PCA9685 channels 0..15 (motor 0..3 in mixer order)"
    if not isinstance(v, list) or len(v) != 4 or len(set(v)) != 4 or \
            any(isinstance(c, bool) or not isinstance(c, int) or not 0 <= c <= 15 for c in v):
        raise _Expected(what)
    return tuple(v)


def _divides_second(lo: int, hi: int) -> Check:
    def check(v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi or 1_000_000 % v:
            raise _Expected(f"an integer {lo}..{hi} that divides 1000000 (a whole number of microseconds), "
                            "e.g. 100, 250, 500, 1000")
        return v

    return check


_ADDRESS = _integer(0x08, 0x77, hex_range=True)
_BUS = _integer(0, 255)
_ROTATION = _integer(0, max(ROTATIONS_DEG))  # PX4 SENS_BOARD_ROT / CAL_MAG0_ROT values (contiguous)
_BAUDS = (4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)

_HARDWARE: dict[str, tuple[type, dict[str, Check]]] = {
    "imu": (ImuConfig, {
        "chip": _one_of("mpu6050"), "bus": _BUS, "address": _ADDRESS, "rotation": _ROTATION,
        "sample_rate_hz": _integer(4, 1000), "dlpf_hz": _one_of(260, 184, 98, 94, 44, 42, 21, 20, 10, 5),
        "gyro_range_dps": _one_of(250, 500, 1000, 2000), "accel_range_g": _one_of(2, 4, 8, 16),
        "use_fifo": _boolean}),
    "baro": (BaroConfig, {
        "chip": _one_of("bmp280"), "bus": _BUS, "address": _one_of(0x76, 0x77, as_hex=True),
        "pressure_oversampling": _one_of(1, 2, 4, 8, 16), "temperature_oversampling": _one_of(1, 2, 4, 8, 16),
        "iir_coefficient": _one_of(0, 2, 4, 8, 16)}),
    "mag": (MagConfig, {
        "chip": _one_of("qmc5883l", "hmc5883l"), "bus": _BUS, "address": _ADDRESS, "rotation": _ROTATION}),
    "gps": (GpsConfig, {
        "device": _text, "baud": _one_of(*_BAUDS), "boot_baud": _one_of(*_BAUDS), "protocol": _one_of("ubx", "nmea"),
        "rate_hz": _number(0.1, 25.0)}),
    "rangefinder": (RangefinderConfig, {
        "device": _text, "baud": _one_of(*_BAUDS), "chip": _one_of("tfmini"),
        "min_distance_m": _number(0.0, 1.0), "max_distance_m": _number(1.0, 100.0)}),
    "pwm": (PwmConfig, {
        "chip": _one_of("pca9685"), "bus": _BUS, "address": _ADDRESS, "frequency_hz": _integer(24, 1526),
        # the ranges of the PWM_MAIN_MIN/MAX/DIS parameters these become the defaults of
        "channels": _channels, "min_us": _integer(800, 1400), "max_us": _integer(1600, 2200),
        "disarmed_us": _integer(0, 2200)}),
}

_VEHICLE: dict[str, Check] = {"sysid": _integer(1, 254), "rate_hz": _divides_second(50, 1000),
                              "state_dir": _text, "param_file": _text, "log_dir": _text}
_PROFILES = ("normal", "onboard", "serial")


# --------------------------------------------------------------------------- the result


@dataclass(frozen=True)
class VehicleConfig:
    """A parsed ``mavfc run`` file. ``source`` is the file as the user named it (for messages)."""

    source: str = "<defaults>"
    sysid: int = 1
    rate_hz: int = 250
    state_dir: Path = Path(".mavfc")
    param_file: Path | None = None
    log_dir: Path | None = None
    params: Mapping[str, float] = field(default_factory=dict)
    hardware: HardwareConfig = field(default_factory=HardwareConfig)
    links: tuple[LinkSpec, ...] = ()


# --------------------------------------------------------------------------- parsing


def load_config(path: str | Path) -> VehicleConfig:
    """Read and check a config file; raises :class:`ConfigError` naming the file and key."""
    source = str(path)
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{source}: not UTF-8 text") from None
    return parse_config(text, source, base_dir=p.parent)


def parse_config(text: str, source: str = "<string>", base_dir: Path | None = None) -> VehicleConfig:
    if _toml is None:  # pragma: no cover - Python 3.10
        raise ConfigError(f"{source}: reading the config needs Python >= 3.11 (tomllib)")
    try:
        doc = _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    base = base_dir if base_dir is not None else Path(".")
    known = {"vehicle", "params", "link", *_HARDWARE}
    for key in doc:
        if key not in known:
            raise ConfigError(f"{source}: unknown table [{key}]; expected one of "
                              f"{', '.join(f'[{k}]' for k in sorted(known - {'link'}))}, [[link]]")

    vehicle = _table(doc, "vehicle", source)
    v = _check_table(vehicle, _VEHICLE, source, "[vehicle]")

    def path_of(key: str) -> Path | None:
        if key not in v:
            return None
        q = Path(v[key]).expanduser()
        return q if q.is_absolute() else base / q

    params = _params(_table(doc, "params", source), source)
    hw: dict[str, Any] = {}
    for name, (cls, checks) in _HARDWARE.items():
        if name in doc:
            hw[name] = cls(**_check_table(_table(doc, name, source), checks, source, f"[{name}]"))
    pwm = hw.get("pwm")
    if pwm is not None and pwm.disarmed_us > pwm.min_us:
        raise ConfigError(f"{source}: [pwm] disarmed_us: expected at most min_us ({pwm.min_us}) so a disarmed "
                          f"ESC never spins, got {pwm.disarmed_us}")
    links = _links(doc.get("link", []), source)
    return VehicleConfig(source=source, sysid=v.get("sysid", 1), rate_hz=v.get("rate_hz", 250),
                         state_dir=path_of("state_dir") or base / ".mavfc", param_file=path_of("param_file"),
                         log_dir=path_of("log_dir"), params=params, hardware=HardwareConfig(**hw),
                         links=links)


def _table(doc: Mapping[str, Any], name: str, source: str) -> Mapping[str, Any]:
    t = doc.get(name, {})
    if not isinstance(t, dict):
        raise ConfigError(f"{source}: {name}: expected a table [{name}], got {t!r}")
    return t


def _check_table(table: Mapping[str, Any], checks: Mapping[str, Check], source: str, where: str) -> dict[str, Any]:
    out = {}
    for key, value in table.items():
        check = checks.get(key)
        if check is None:
            raise ConfigError(f"{source}: {where} {key}: unknown key; expected one of {', '.join(checks)}")
        try:
            out[key] = check(value)
        except _Expected as e:
            raise ConfigError(f"{source}: {where} {key}: expected {e.what}, got {value!r}") from None
    return out


def _params(table: Mapping[str, Any], source: str) -> dict[str, float]:
    out = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: [params] {name}: expected a number, got {value!r}")
        out[name] = float(value)
    return out


def _endpoint(value: Any, what: str, *, port_only_ok: bool) -> tuple[str, int]:
    """``"HOST:PORT"`` (or a bare port number where allowed)."""
    if port_only_ok and isinstance(value, int) and not isinstance(value, bool):
        host, port = "0.0.0.0", value
    elif isinstance(value, str) and value.rpartition(":")[0]:
        host, _, port_text = value.rpartition(":")
        if not port_text.isdigit():
            raise _Expected(what)
        port = int(port_text)
    else:
        raise _Expected(what)
    if not 0 <= port <= 65535 or (not port_only_ok and port == 0):
        raise _Expected(what)
    return host, port


def _links(entries: Any, source: str) -> tuple[LinkSpec, ...]:
    if not isinstance(entries, list):
        raise ConfigError(f"{source}: link: expected [[link]] entries, got {entries!r}")
    out: list[LinkSpec] = []
    for i, entry in enumerate(entries, 1):
        where = f"[[link]] #{i}"
        kind = entry.get("type")
        common = {"type": _one_of("udp", "serial"), "profile": _one_of(*_PROFILES), "name": _text,
                  "rate": _integer(100, 10_000_000)}
        if kind == "udp":
            bind_what = "\"HOST:PORT\" or a port number 0..65535"
            remote_what = "\"HOST:PORT\" with a port 1..65535"
            checks = {**common, "bind": lambda x, w=bind_what: _endpoint(x, w, port_only_ok=True),
                      "remote": lambda x, w=remote_what: _endpoint(x, w, port_only_ok=False)}
            t = _check_table(entry, checks, source, where)
            if "bind" not in t:
                raise ConfigError(f"{source}: {where} bind: missing; expected {bind_what}")
            host, port = t["bind"]
            out.append(UdpLinkSpec(port, t.get("remote"), host, profile=t.get("profile", "normal"),
                                   budget_bytes_s=float(t.get("rate", 2_000_000)), name=t.get("name")))
        elif kind == "serial":
            checks = {**common, "device": _text, "baud": _one_of(*_BAUDS)}
            t = _check_table(entry, checks, source, where)
            if "device" not in t:
                raise ConfigError(f"{source}: {where} device: missing; expected a serial device path")
            rate = t.get("rate")
            out.append(SerialLinkSpec(t["device"], t.get("baud", 57600), profile=t.get("profile", "serial"),
                                      budget_bytes_s=float(rate) if rate is not None else None, name=t.get("name")))
        else:
            raise ConfigError(f"{source}: {where} type: expected 'udp' or 'serial', got {kind!r}")
    return tuple(out)


def describe(cfg: VehicleConfig) -> list[str]:
    """One line per device and link, for the boot banner."""
    hw = cfg.hardware
    lines = []
    for name in ("imu", "pwm", "baro", "mag", "gps", "rangefinder"):
        dev = getattr(hw, name)
        if dev is None:
            continue
        where = (f"{dev.device} at {dev.baud} baud" if name in ("gps", "rangefinder") else
                 f"bus {dev.bus} address {dev.address:#04x}" if dev.address is not None else f"bus {dev.bus}")
        chip = getattr(dev, "chip", getattr(dev, "protocol", ""))
        lines.append(f"{name}: {chip} on {where}")
    for spec in cfg.links:
        lines.append(f"link: {spec}")
    return lines


__all__ = ["ConfigError", "VehicleConfig", "describe", "load_config", "parse_config"]
