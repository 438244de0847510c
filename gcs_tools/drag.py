"""``drag LOG``: the airframe's momentum drag coefficient (PX4's ``EKF2_MCOEF``) and the flight's
mean wind, fitted to a flight log, so the wind the vehicle reports is right on *your* airframe.

    mavfc-gcs drag logs/2026-12-22_10-00-00.ulg              # fit MCOEF and the wind together
    mavfc-gcs drag flight.ulg --calm                          # a calm day: fit MCOEF alone
    mavfc-gcs params set EKF2_MCOEF 0.21                      # then set what it printed

The model is the vehicle's own (mavfc's wind estimator, PX4's drag fusion): a multicopter's thrust
is along body z, so the body x/y specific force is drag, ``f = -MCOEF * (body x/y of (v - w))``.
With the unknowns ``(MCOEF, MCOEF * w_n, MCOEF * w_e)`` that is linear, and a least-squares fit
over the in-air samples gives all three (the wind assumed steady over the flight). Hovering alone
cannot tell a strong drag in a light wind from a light drag in a strong wind: fly legs in several
directions (a square, a survey mission) at a few m/s, or use ``--calm`` when there is no wind.

It reads PX4's topic and field names, so PX4 logs work too: ``vehicle_local_position`` (vx, vy,
vz, ax, ay, az: the estimator's bias-corrected acceleration), ``vehicle_attitude`` (q) and, to
keep only the samples in the air, ``vehicle_land_detected`` (landed). Needs ``pyulog``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

GRAVITY_M_S2 = 9.80665
MIN_SAMPLES = 50
MAX_REL_ERROR = 0.2  # a coefficient known worse than this (1 sigma) is not worth setting


def _rotation_transposed(q: np.ndarray) -> np.ndarray:
    """NED -> body matrices (N x 3 x 3) from w, x, y, z rows (body FRD -> NED quaternions)."""
    w, x, y, z = q / np.linalg.norm(q, axis=0)
    r = np.empty((q.shape[1], 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return np.transpose(r, (0, 2, 1))


def read_samples(path: str | Path) -> dict[str, np.ndarray]:
    """In-air samples at the local-position times: body x/y specific force ``f`` (N x 2), body x/y
    velocity ``vb`` (N x 2) and ``C`` (N x 2 x 2, the body x/y of a unit north and a unit east)."""
    from gcs_tools.link import GcsError

    try:
        from pyulog import ULog
    except ImportError:
        raise GcsError("drag needs pyulog: pip install pyulog") from None
    log = ULog(str(path), ["vehicle_local_position", "vehicle_attitude", "vehicle_land_detected"])
    data = {d.name: d.data for d in log.data_list if d.multi_id == 0}
    for need in ("vehicle_local_position", "vehicle_attitude"):
        if need not in data:
            raise GcsError(f"{path}: no {need} in the log")
    lp, att = data["vehicle_local_position"], data["vehicle_attitude"]
    t = lp["timestamp"].astype(np.int64)
    ta = att["timestamp"].astype(np.int64)
    # the attitude sample nearest each position sample
    i = np.clip(np.searchsorted(ta, t), 1, len(ta) - 1)
    i -= ((t - ta[i - 1]) < (ta[i] - t)).astype(i.dtype)
    q = np.vstack([att[f"q[{k}]"][i] for k in range(4)]).astype(float)
    keep = np.abs(ta[i] - t) < 50_000
    if "xy_valid" in lp:
        keep &= lp["xy_valid"].astype(bool)
    land = data.get("vehicle_land_detected")
    if land is not None and len(land["timestamp"]):
        tl = land["timestamp"].astype(np.int64)
        j = np.searchsorted(tl, t, side="right") - 1
        landed = np.where(j >= 0, land["landed"][np.clip(j, 0, None)].astype(bool), True)
        keep &= ~landed
    a = np.vstack([lp["ax"], lp["ay"], lp["az"] - GRAVITY_M_S2]).astype(float).T
    v = np.vstack([lp["vx"], lp["vy"], lp["vz"]]).astype(float).T
    keep &= np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(v), axis=1) & np.all(np.isfinite(q), axis=0)
    rt = _rotation_transposed(q[:, keep])
    f = np.einsum("nij,nj->ni", rt, a[keep])[:, :2]
    vb = np.einsum("nij,nj->ni", rt, v[keep])[:, :2]
    return {"f": f, "vb": vb, "C": rt[:, :2, :2]}


def fit(s: dict[str, np.ndarray], calm: bool = False) -> dict[str, Any]:
    """Least squares of ``f = -c vb + C u`` (``u = c w``; with ``calm`` u = 0): the coefficient, the
    wind and their 1-sigma from the residual, the residual RMS, the number of samples."""
    from gcs_tools.link import GcsError

    f, vb, c_ne = s["f"], s["vb"], s["C"]
    n = len(f)
    if n < MIN_SAMPLES:
        raise GcsError(f"only {n} samples in the air (need {MIN_SAMPLES}): fly longer")
    cols = [-vb.reshape(-1)]
    if not calm:
        cols += [c_ne[:, :, 0].reshape(-1), c_ne[:, :, 1].reshape(-1)]
    a = np.column_stack(cols)
    b = f.reshape(-1)
    theta, *_ = np.linalg.lstsq(a, b, rcond=None)
    resid = b - a @ theta
    dof = max(1, len(b) - len(theta))
    sigma2 = float(resid @ resid) / dof
    cov = sigma2 * np.linalg.pinv(a.T @ a)
    c = float(theta[0])
    out: dict[str, Any] = {"mcoef_1_s": c, "mcoef_sigma_1_s": math.sqrt(max(0.0, cov[0, 0])), "samples": n,
                           "residual_rms_m_s2": math.sqrt(sigma2), "calm": calm}
    if calm:
        out["wind_ne_m_s"] = [0.0, 0.0]
    elif c > 0.0:
        out["wind_ne_m_s"] = [float(theta[1]) / c, float(theta[2]) / c]
    else:
        out["wind_ne_m_s"] = [math.nan, math.nan]
    out["usable"] = c > 0.0 and out["mcoef_sigma_1_s"] < MAX_REL_ERROR * c
    return out


def report(r: dict[str, Any]) -> str:
    wn, we = r["wind_ne_m_s"]
    lines = [f"EKF2_MCOEF = {r['mcoef_1_s']:.4f} 1/s (1-sigma {r['mcoef_sigma_1_s']:.4f}), "
             f"{r['samples']} samples in the air, residual {r['residual_rms_m_s2']:.3f} m/s^2"]
    if r["calm"]:
        lines.append("wind assumed calm (--calm)")
    elif math.isfinite(wn):
        lines.append(f"mean wind over the flight: {math.hypot(wn, we):.2f} m/s towards "
                     f"{math.degrees(math.atan2(we, wn)) % 360.0:.0f} deg (north {wn:.2f}, east {we:.2f})")
    if r["usable"]:
        lines.append(f"set it: mavfc-gcs params set EKF2_MCOEF {r['mcoef_1_s']:.4f}")
    else:
        lines.append("not determined: the air speed hardly varied. Fly legs in several directions at a few "
                     "m/s, or use --calm on a calm day")
    return "\n".join(lines)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("log", help="a ULog file (.ulg) of a flight in the air for a while")
    ap.add_argument("--calm", action="store_true", help="assume no wind and fit the coefficient alone")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")


def run(a: argparse.Namespace, _v: object = None) -> int:
    from gcs_tools.ulog_files import read_or_fail

    r = fit(read_or_fail(a.log, read_samples), a.calm)
    if a.json:
        json.dump(r, sys.stdout, indent=2)
        print()
    else:
        print(report(r))
    return 0 if r["usable"] else 1
