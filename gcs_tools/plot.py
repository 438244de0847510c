"""``plot LOG``: the paper's figures from any flight's ULog: tracking plots (attitude, body rates,
position against their setpoints), the 2-D trajectory, step responses, and a text summary of the
tracking errors (max / RMS) with each step's rise time and overshoot.

    python -m gcs_tools plot logs/2026-12-15_20-01-07.ulg              # PNGs into logs/2026-12-15_20-01-07_plots/
    python -m gcs_tools plot flight.ulg --out figs --json              # the summary as JSON too

It reads PX4's topic and field names (so PX4 logs work too): ``vehicle_attitude`` (q[0..3]),
``vehicle_attitude_setpoint`` (q_d[0..3]), ``vehicle_angular_velocity`` (xyz[0..2]),
``vehicle_rates_setpoint`` (roll, pitch, yaw), ``vehicle_local_position`` (x, y, z) and
``vehicle_local_position_setpoint`` (x, y, z). A missing topic skips its figure and says so. With
PX4's ``wind`` topic (windspeed_north / _east) in the log, also ``wind.png`` and the mean wind.

Errors are measured at each measurement sample against the setpoint in force at that time (the
latest setpoint sample, zero-order hold), only while setpoints are being published and finite
(a NaN position setpoint means "not position-controlled" and is not an error). Yaw errors wrap.
Needs ``pyulog`` and ``matplotlib``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

STALE_S = 0.5  # a setpoint older than this no longer counts (the controller has moved on)
STEP_MIN = {"attitude": 1.0, "rates": 1.0, "position": 0.2}  # deg, deg/s, m: smaller jumps are no step


@dataclass
class Series:
    t_s: np.ndarray
    values: dict[str, np.ndarray]


def euler_deg(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw in degrees from w, x, y, z rows (FRD -> NED, ZYX)."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(roll), np.degrees(pitch), np.degrees(yaw)


def read_log(path: str | Path) -> tuple[dict[str, Series], list[str]]:
    """The six tracking topics as Series (seconds from the log start); notes on what was missing."""
    from gcs_tools.link import GcsError

    try:
        from pyulog import ULog
    except ImportError:
        raise GcsError("plot needs pyulog: pip install pyulog") from None
    names = ["vehicle_attitude", "vehicle_attitude_setpoint", "vehicle_angular_velocity", "vehicle_rates_setpoint",
             "vehicle_local_position", "vehicle_local_position_setpoint"]
    log = ULog(str(path), [*names, "wind"])  # wind: optional (the drag estimate; a PX4 MC log may not have it)
    t0 = log.start_timestamp
    data = {d.name: d.data for d in log.data_list if d.multi_id == 0}
    out: dict[str, Series] = {}
    notes = []

    def t(d: dict[str, np.ndarray]) -> np.ndarray:
        return (d["timestamp"].astype(np.int64) - t0) / 1e6

    def q(d: dict[str, np.ndarray], f: str) -> np.ndarray:
        return np.vstack([d[f"{f}[{i}]"] for i in range(4)]).astype(float)

    for name, d in data.items():
        if name == "vehicle_attitude":
            r, p, y = euler_deg(q(d, "q"))
            out["attitude"] = Series(t(d), {"roll": r, "pitch": p, "yaw": y})
        elif name == "vehicle_attitude_setpoint":
            r, p, y = euler_deg(q(d, "q_d"))
            out["attitude_sp"] = Series(t(d), {"roll": r, "pitch": p, "yaw": y})
        elif name == "vehicle_angular_velocity":
            out["rates"] = Series(t(d), {a: np.degrees(d[f"xyz[{i}]"].astype(float))
                                         for i, a in enumerate(("roll", "pitch", "yaw"))})
        elif name == "vehicle_rates_setpoint":
            out["rates_sp"] = Series(t(d), {a: np.degrees(d[a].astype(float)) for a in ("roll", "pitch", "yaw")})
        elif name == "vehicle_local_position":
            out["position"] = Series(t(d), {a: d[a].astype(float) for a in ("x", "y", "z")})
        elif name == "vehicle_local_position_setpoint":
            out["position_sp"] = Series(t(d), {a: d[a].astype(float) for a in ("x", "y", "z")})
        elif name == "wind" and "windspeed_north" in d:
            n, e = d["windspeed_north"].astype(float), d["windspeed_east"].astype(float)
            out["wind"] = Series(t(d), {"north": n, "east": e, "speed": np.hypot(n, e)})
    for n in names:
        if n not in data:
            notes.append(f"{n}: not in the log (or no samples)")
    return out, notes


def held(sp: Series, axis: str, t: np.ndarray) -> np.ndarray:
    """The setpoint in force at each time of ``t`` (zero-order hold; NaN before the first, or stale)."""
    idx = np.searchsorted(sp.t_s, t, side="right") - 1
    ok = (idx >= 0) & (t - sp.t_s[np.clip(idx, 0, None)] <= STALE_S)
    out = np.full(t.shape, np.nan)
    out[ok] = sp.values[axis][idx[ok]]
    return out


def tracking_errors(series: dict[str, Series]) -> dict[str, dict[str, float]]:
    """{'attitude.roll': {'max': .., 'rms': .., 'n': ..}, ...} in deg, deg/s and m."""
    out: dict[str, dict[str, float]] = {}
    for group, axes in (("attitude", ("roll", "pitch", "yaw")), ("rates", ("roll", "pitch", "yaw")),
                        ("position", ("x", "y", "z"))):
        meas, sp = series.get(group), series.get(group + "_sp")
        if meas is None or sp is None:
            continue
        for axis in axes:
            err = meas.values[axis] - held(sp, axis, meas.t_s)
            if group == "attitude" and axis == "yaw":
                err = (err + 180.0) % 360.0 - 180.0
            err = err[np.isfinite(err)]
            if err.size:
                out[f"{group}.{axis}"] = {"max": float(np.max(np.abs(err))), "rms": float(np.sqrt(np.mean(err ** 2))),
                                          "n": int(err.size)}
    return out


def largest_step(series: dict[str, Series], group: str) -> dict[str, Any] | None:
    """The largest setpoint jump of a group, with its response's rise time (10-90 %) and overshoot."""
    meas, sp = series.get(group), series.get(group + "_sp")
    if meas is None or sp is None or sp.t_s.size < 2:
        return None
    best: dict[str, Any] | None = None
    for axis, v in sp.values.items():
        jumps = np.abs(np.diff(v))
        jumps[~np.isfinite(jumps)] = 0.0
        if not jumps.size:
            continue
        k = int(np.argmax(jumps))
        if jumps[k] >= STEP_MIN[group] and (best is None or jumps[k] > best["size"]):
            best = {"axis": axis, "t_s": float(sp.t_s[k + 1]), "from": float(v[k]), "to": float(v[k + 1]),
                    "size": float(jumps[k])}
    if best is None:
        return None
    t, y = meas.t_s, meas.values[best["axis"]]
    window = (t >= best["t_s"]) & (t <= best["t_s"] + 10.0)
    frac = (y[window] - best["from"]) / (best["to"] - best["from"])
    tw = t[window] - best["t_s"]

    def first(level: float) -> float:
        hit = np.nonzero(frac >= level)[0]
        return float(tw[hit[0]]) if hit.size else math.nan

    best["rise_time_s"] = first(0.9) - first(0.1)
    best["overshoot_pct"] = float(max(0.0, (np.max(frac) - 1.0) * 100.0)) if frac.size else math.nan
    return best


def summary_text(errors: dict[str, dict[str, float]], steps: dict[str, dict[str, Any] | None],
                 notes: list[str]) -> str:
    units = {"attitude": "deg", "rates": "deg/s", "position": "m"}
    lines = ["tracking error (measurement - setpoint)      max         RMS   samples"]
    for key, e in errors.items():
        u = units[key.split(".")[0]]
        lines.append(f"  {key:<20} {e['max']:>12.4f} {u:<5} {e['rms']:>10.4f} {u:<5} {e['n']:>7}")
    if not errors:
        lines.append("  (no measurement/setpoint pair in this log)")
    for group, s in steps.items():
        if s:
            u = units[group]
            rise = (f"{s['rise_time_s']:.3f} s" if math.isfinite(s["rise_time_s"])
                    else "not reached within 10 s")
            lines.append(f"step {group}.{s['axis']}: {round(s['from'], 4):g} -> {round(s['to'], 4):g} {u} "
                         f"at {s['t_s']:.2f} s: rise time (10-90 %) {rise}, overshoot {s['overshoot_pct']:.1f} %")
    lines += [f"note: {n}" for n in notes]
    return "\n".join(lines)


def wind_summary(series: dict[str, Series]) -> dict[str, float] | None:
    """The logged wind estimate (PX4's ``wind`` topic): its mean vector, the direction the air goes,
    and the largest speed; None without one."""
    w = series.get("wind")
    if w is None or w.t_s.size == 0:
        return None
    n, e = float(np.mean(w.values["north"])), float(np.mean(w.values["east"]))
    return {"north_m_s": n, "east_m_s": e, "speed_m_s": math.hypot(n, e),
            "towards_deg": math.degrees(math.atan2(e, n)) % 360.0, "max_speed_m_s": float(np.max(w.values["speed"]))}


def _figure(series: dict[str, Series], group: str, axes: tuple[str, ...], unit: str, out: Path) -> Path | None:
    import matplotlib.pyplot as plt

    meas, sp = series.get(group), series.get(group + "_sp")
    if meas is None:
        return None
    fig, axs = plt.subplots(len(axes), 1, figsize=(9, 2.4 * len(axes)), sharex=True)
    for ax, axis in zip(axs, axes):
        ax.plot(meas.t_s, meas.values[axis], label=f"{axis}", lw=1.2)
        if sp is not None:
            ax.step(sp.t_s, sp.values[axis], where="post", label=f"{axis} setpoint", lw=1.0, ls="--")
        ax.set_ylabel(f"{axis} ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("time (s)")
    fig.suptitle(f"{group} tracking")
    fig.tight_layout()
    path = out / f"{group}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def make_plots(series: dict[str, Series], steps: dict[str, dict[str, Any] | None], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = [p for p in (_figure(series, "attitude", ("roll", "pitch", "yaw"), "deg", out),
                         _figure(series, "rates", ("roll", "pitch", "yaw"), "deg/s", out),
                         _figure(series, "position", ("x", "y", "z"), "m", out)) if p]
    pos = series.get("position")
    if pos is not None:
        fig, ax = plt.subplots(figsize=(6, 6))
        ax.plot(pos.values["y"], pos.values["x"], label="flown")
        sp = series.get("position_sp")
        if sp is not None:
            ax.plot(sp.values["y"], sp.values["x"], "--", label="setpoint")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title("trajectory (top view)")
        fig.tight_layout()
        fig.savefig(out / "trajectory.png", dpi=110)
        plt.close(fig)
        paths.append(out / "trajectory.png")
    wind = series.get("wind")
    if wind is not None and wind.t_s.size:
        fig, ax = plt.subplots(figsize=(9, 3.2))
        for axis in ("north", "east", "speed"):
            ax.plot(wind.t_s, wind.values[axis], label=axis, lw=1.2, ls="-" if axis == "speed" else "--")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("wind (m/s, where the air goes)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title("wind estimate (from the rotors' drag)")
        fig.tight_layout()
        fig.savefig(out / "wind.png", dpi=110)
        plt.close(fig)
        paths.append(out / "wind.png")
    found = [(g, s) for g, s in steps.items() if s]
    if found:
        fig, axs = plt.subplots(len(found), 1, figsize=(8, 2.8 * len(found)), squeeze=False)
        for ax, (group, s) in zip(axs[:, 0], found):
            meas = series[group]
            window = (meas.t_s >= s["t_s"] - 1.0) & (meas.t_s <= s["t_s"] + 8.0)
            ax.plot(meas.t_s[window] - s["t_s"], meas.values[s["axis"]][window], label="response")
            ax.step([-1.0, 0.0, 8.0], [s["from"], s["to"], s["to"]], where="post", ls="--", label="setpoint")
            ax.set_title(f"{group}.{s['axis']} step: rise {s['rise_time_s']:.2f} s, "
                         f"overshoot {s['overshoot_pct']:.1f} %", fontsize=10)
            ax.set_xlabel("time after the step (s)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "step_response.png", dpi=110)
        plt.close(fig)
        paths.append(out / "step_response.png")
    return paths


def analyse(path: str | Path) -> dict[str, Any]:
    series, notes = read_log(path)
    steps = {g: largest_step(series, g) for g in ("attitude", "rates", "position")}
    return {"series": series, "errors": tracking_errors(series), "steps": steps, "notes": notes,
            "wind": wind_summary(series)}


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("log", help="a ULog file (.ulg)")
    ap.add_argument("--out", help="directory for the PNGs (default: <log>_plots next to the log)")
    ap.add_argument("--no-png", action="store_true", help="only the text summary")
    ap.add_argument("--json", action="store_true", help="also print the summary as JSON")


def run(a: argparse.Namespace, _v: object = None) -> int:
    from gcs_tools.ulog_files import read_or_fail

    log = Path(a.log)
    result = read_or_fail(log, analyse, " (logs are in `mavfc sil --log-dir`, ./logs by default)")
    print(summary_text(result["errors"], result["steps"], result["notes"]))
    if (w := result["wind"]) is not None:
        print(f"wind (estimated): mean {w['speed_m_s']:.2f} m/s towards {w['towards_deg']:.0f} deg "
              f"(north {w['north_m_s']:.2f}, east {w['east_m_s']:.2f}), at most {w['max_speed_m_s']:.2f} m/s")
    if not a.no_png:
        out = Path(a.out) if a.out else log.with_name(log.stem + "_plots")
        for p in make_plots(result["series"], result["steps"], out):
            print(f"wrote {p}")
    if a.json:
        json.dump({"errors": result["errors"], "steps": result["steps"], "notes": result["notes"],
                   "wind": result["wind"]}, sys.stdout, indent=2)
        print()
    return 0
