"""The paper's five flight experiments, flown in SIL, with metrics next to the paper's figures.

Each experiment drives the autopilot the way the paper's ground "command sender" did: through
bus messages (``vehicle_command`` to arm and pick the mode, ``pilot_setpoint`` for the command,
``mission`` for the list of points). Nothing reaches into a controller.

Protocol, the same for all five: arm on the ground, take off to 2 m in position hold, settle for
``SETTLE_S``, apply the step, hold ``HOLD_S`` = 10 s. Accuracy metric = the largest absolute error
over the last 5 s of the hold (the paper's "error no more than"), reported with its RMS, plus rise
time (10 -> 90 %), settling time (to within 2 % of the step, or the accuracy target if larger) and
overshoot.

With no truth in the loop (``--feedback estimator`` / ``madgwick``) every experiment also reports
the estimator's error against the simulator's truth over the same span as its accuracy metric (the
last 5 s; for the trajectory, the flight through the square), as ``info`` metrics:
``est_h_error_*`` / ``est_v_error_*`` (position, horizontal and vertical) and
``est_tilt_error_max`` (the angle between the estimated and the true body z axis). They split a
miss into estimation and control: the truth error is at most their sum. With wind on, also
``est_wind_error_max`` / ``_rms``: the wind estimate (:mod:`mavfc.modules.wind_estimator`) against
the air's velocity at that instant, gusts included.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mavfc.frames import euler_from_q, q_rotate
from mavfc.msgs import CommandId, Mission, MissionItem, NavState, PilotSetpoint, VehicleCommand
from mavfc.stack import NO_TRUTH

from .sil import Sil, SilConfig

SETTLE_S = 8.0
HOLD_S = 10.0
WINDOW_S = 5.0
ALT_M = 2.0

PAPER = {"rate": 0.2, "angle": 0.35, "position": 0.4, "altitude": 0.05}  # deg/s, deg, m, m
TRUTH_TARGET_FACTOR = 5.0  # `default` + truth feedback must be 5x better than the paper

RATE_STEP_DEG_S = 2.0  # held 10 s: the vehicle rolls to 20 deg, with altitude hold on
ANGLE_STEP_DEG = 5.0
POSITION_STEP = (2.0, 2.0)
ALT_STEP_M = 1.0  # 2 m -> 3 m
SQUARE = [(2.0, 2.0), (-2.0, 2.0), (-2.0, -2.0), (2.0, -2.0), (2.0, 2.0)]
SQUARE_ACCEPT_M = 0.1

EXPERIMENTS = ("rate-step", "angle-step", "position-hold", "trajectory", "altitude-hold")

# The speeds and limits the paper's experiments were designed and measured with (mavfc's defaults
# until they became PX4's: 5 m/s cruise, 12 m/s maximum, 3 m/s^2, 45 deg). Pinned here so the
# experiments fly as they always did and stay comparable with the paper; a value given in
# ``SilConfig.params`` still wins.
EXPERIMENT_PARAMS: dict[str, float] = {
    "MPC_XY_CRUISE": 1.0, "MPC_ACC_HOR": 1.0, "MPC_XY_VEL_MAX": 2.0, "MPC_Z_VEL_MAX_DN": 1.0,
    "MPC_TILTMAX_AIR": 30.0,
    "MPC_XY_TRAJ_P": 0.0,  # the paper's follower stops at every point of the square
}


@dataclass
class Metric:
    experiment: str
    metric: str
    value: float
    unit: str
    paper: float | None
    target: float | None
    better: str = "lower"  # "lower", "higher" or "info"

    @property
    def passed(self) -> bool:
        if self.target is None or self.better == "info":
            return True
        if not math.isfinite(self.value):
            return False
        return self.value <= self.target if self.better == "lower" else self.value >= self.target

    def as_dict(self) -> dict[str, object]:
        return {"experiment": self.experiment, "metric": self.metric, "value": self.value, "unit": self.unit,
                "paper": self.paper, "target": self.target, "pass": self.passed}


@dataclass
class Run:
    name: str
    cfg: SilConfig
    rows: list[dict[str, float]] = field(default_factory=list)
    t_step: float = 0.0
    metrics: list[Metric] = field(default_factory=list)
    signal: str = ""  # column plotted against its setpoint
    setpoint: str = ""


# --------------------------------------------------------------------------- driving the vehicle


class Pilot:
    """The command sender: publishes commands and setpoints on the autopilot's bus."""

    def __init__(self, sil: Sil) -> None:
        self.sil = sil
        self._cmd = sil.bus.publication("vehicle_command")
        self._sp = sil.bus.publication("pilot_setpoint")
        self._mission = sil.bus.publication("mission")
        self.setpoint = PilotSetpoint(0, 0)

    def command(self, command: CommandId, *params: float, nav_state: NavState | None = None) -> None:
        now = self.sil.clock.now_us()
        p = list(params) + [math.nan] * (7 - len(params))
        self._cmd.publish(VehicleCommand(now, now, command, *p, nav_state=nav_state))

    def arm(self) -> None:
        self.command(CommandId.ARM_DISARM, 1.0)

    def mode(self, nav: NavState) -> None:
        self.command(CommandId.SET_MODE, nav_state=nav)

    def set(self, **fields: object) -> None:
        now = self.sil.clock.now_us()
        self.setpoint = self.setpoint._replace(timestamp_us=now, timestamp_sample_us=now, **fields)
        self._sp.publish(self.setpoint)

    def refresh(self) -> None:
        """Re-send the current setpoint (the autopilot drops stale pilot input)."""
        self.set()

    def mission(self, points: list[tuple[float, float, float]], accept_m: float) -> None:
        now = self.sil.clock.now_us()
        items = tuple(MissionItem(p, accept_m, 0.0) for p in points)
        self._mission.publish(Mission(now, now, items, mission_id=1))


def _log_row(sil: Sil) -> dict[str, float]:
    s = sil.sim.state
    roll, pitch, yaw = euler_from_q(s.q_wxyz)
    x, y, z = s.position_ned
    p, q, r = s.rates_frd
    m = sil.sim.motor_command
    return {"t": sil.t_s, "x": x, "y": y, "z": z, "alt": -z, "vx": s.velocity_ned[0], "vy": s.velocity_ned[1],
            "vz": s.velocity_ned[2], "roll_deg": math.degrees(roll), "pitch_deg": math.degrees(pitch),
            "yaw_deg": math.degrees(yaw), "p_deg_s": math.degrees(p), "q_deg_s": math.degrees(q),
            "r_deg_s": math.degrees(r), "m0": m[0], "m1": m[1], "m2": m[2], "m3": m[3]}


class _EstimateLog:
    """Adds the estimator's position and tilt to each logged row (columns ``est_*``), beside the truth."""

    def __init__(self, sil: Sil) -> None:
        self._lpos = sil.bus.subscription("vehicle_local_position")
        self._att = sil.bus.subscription("vehicle_attitude")
        self._wind = sil.bus.subscription("vehicle_wind")

    def __call__(self, sil: Sil, row: dict[str, float]) -> None:
        lp, att, wind = self._lpos.latest(), self._att.latest(), self._wind.latest()
        nan = math.nan
        ex, ey, ez = lp.position_ned_m if lp is not None else (nan, nan, nan)
        row["est_x"], row["est_y"], row["est_z"] = ex, ey, ez
        tw = sil.sim.wind.value  # this instant's air velocity, gust included
        row["est_wind_err"] = (nan if wind is None else
                               math.hypot(wind.wind_ne_m_s[0] - tw[0], wind.wind_ne_m_s[1] - tw[1]))
        if att is None:
            row["est_tilt_err_deg"] = nan
            return
        a = q_rotate(att.q_wxyz, (0.0, 0.0, 1.0))
        b = q_rotate(sil.sim.state.q_wxyz, (0.0, 0.0, 1.0))
        c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        row["est_tilt_err_deg"] = math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _estimate_metrics(run: Run, rows: list[dict[str, float]]) -> None:
    """Estimate-versus-truth error over ``rows`` (info metrics; only with no truth in the loop)."""
    if run.cfg.feedback not in NO_TRUTH or not rows:
        return
    eh = [math.hypot(r["est_x"] - r["x"], r["est_y"] - r["y"]) for r in rows]
    ev = [abs(r["est_z"] - r["z"]) for r in rows]
    et = [r["est_tilt_err_deg"] for r in rows]

    def rms(v: list[float]) -> float:
        return math.sqrt(sum(e * e for e in v) / len(v))

    name = run.name
    run.metrics += [
        Metric(name, "est_h_error_max", max(eh), "m", None, None, "info"),
        Metric(name, "est_h_error_rms", rms(eh), "m", None, None, "info"),
        Metric(name, "est_v_error_max", max(ev), "m", None, None, "info"),
        Metric(name, "est_v_error_rms", rms(ev), "m", None, None, "info"),
        Metric(name, "est_tilt_error_max", max(et), "deg", None, None, "info"),
    ]
    cfg = run.cfg
    if any(cfg.wind_ned_m_s) or cfg.wind_gust_sigma_m_s > 0.0:  # the wind estimate against the wind blowing
        ew = [r["est_wind_err"] for r in rows if math.isfinite(r["est_wind_err"])]
        run.metrics += [
            Metric(name, "est_wind_error_max", max(ew) if ew else math.nan, "m/s", None, None, "info"),
            Metric(name, "est_wind_error_rms", rms(ew) if ew else math.nan, "m/s", None, None, "info"),
        ]


def _fly(run: Run, setup: Callable[[Pilot], None], step: Callable[[Pilot], None],
         extra: Callable[[Sil, dict[str, float]], None] | None = None, hold_s: float = HOLD_S,
         until: Callable[[Sil], bool] | None = None, max_s: float = 60.0) -> Sil:
    for name, value in EXPERIMENT_PARAMS.items():
        run.cfg.params.setdefault(name, value)
    sil = Sil(run.cfg)
    pilot = Pilot(sil)
    est_log = _EstimateLog(sil) if run.cfg.feedback in NO_TRUTH else None
    log_every = max(1, sil.cfg.rate_hz // 100)  # log at 100 Hz
    n = [0]

    def tick(s: Sil) -> None:
        n[0] += 1
        if n[0] % 25 == 0:
            pilot.refresh()
        if n[0] % log_every == 0:
            row = _log_row(s)
            if est_log is not None:
                est_log(s, row)
            if extra is not None:
                extra(s, row)
            run.rows.append(row)

    sil.run_for(0.5)  # on the ground: let the estimators start before arming (pre-arm checks need them)
    setup(pilot)
    sil.run_for(SETTLE_S, tick)
    run.t_step = sil.t_s
    step(pilot)
    if until is not None:  # fly until a condition (e.g. last waypoint reached), then hold
        t0 = sil.t_s
        while not until(sil) and sil.t_s - t0 < max_s:
            sil.run_for(0.1, tick)
        run.t_step = sil.t_s
    sil.run_for(hold_s, tick)
    return sil


def _takeoff_setup(pilot: Pilot) -> None:
    pilot.set(position_ned_m=(0.0, 0.0, -ALT_M), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()


# --------------------------------------------------------------------------- metrics


def _window_rows(run: Run) -> list[dict[str, float]]:
    t_end = run.rows[-1]["t"]
    return [r for r in run.rows if r["t"] >= t_end - WINDOW_S]


def _window(run: Run, col: str, sp: float) -> tuple[float, float]:
    errs = [abs(r[col] - sp) for r in _window_rows(run)]
    return max(errs), math.sqrt(sum(e * e for e in errs) / len(errs))


def _step_metrics(run: Run, col: str, start: float, final: float, band: float) -> tuple[float, float, float]:
    """(rise time 10-90 %, settling time to within ``band``, overshoot %) after the step."""
    rows = [r for r in run.rows if r["t"] >= run.t_step]
    amp = final - start
    t10 = t90 = math.nan
    peak = 0.0
    settle = rows[0]["t"]
    for r in rows:
        frac = (r[col] - start) / amp if amp else 1.0
        if math.isnan(t10) and frac >= 0.1:
            t10 = r["t"]
        if math.isnan(t90) and frac >= 0.9:
            t90 = r["t"]
        peak = max(peak, frac - 1.0)
        if abs(r[col] - final) > band:
            settle = r["t"]
    return t90 - t10, settle - run.t_step, 100.0 * peak


def _targets(cfg: SilConfig, kind: str) -> float:
    paper = PAPER[kind]
    if cfg.profile == "default" and cfg.feedback == "truth":
        return paper / TRUTH_TARGET_FACTOR
    return paper


def _accuracy(run: Run, kind: str, col: str, sp: float, unit: str, start: float) -> None:
    e_max, e_rms = _window(run, col, sp)
    target = _targets(run.cfg, kind)
    rise, settle, over = _step_metrics(run, col, start, sp, max(0.02 * abs(sp - start), target))
    name = run.name
    run.metrics += [
        Metric(name, f"{kind}_error_max", e_max, unit, PAPER[kind], target),
        Metric(name, f"{kind}_error_rms", e_rms, unit, None, None, "info"),
        Metric(name, "rise_time", rise, "s", None, None, "info"),
        Metric(name, "settling_time", settle, "s", None, None, "info"),
        Metric(name, "overshoot", over, "%", None, None, "info"),
    ]
    run.signal, run.setpoint = col, f"{sp}"
    if run.name != "trajectory":  # the trajectory reports them over the flight through the square
        _estimate_metrics(run, _window_rows(run))


# --------------------------------------------------------------------------- the five experiments


def rate_step(cfg: SilConfig) -> Run:
    run = Run("rate-step", cfg)
    sp_rad = math.radians(RATE_STEP_DEG_S)

    def step(p: Pilot) -> None:
        p.set(rates_frd_rad_s=(sp_rad, 0.0, 0.0), altitude_m=ALT_M)
        p.mode(NavState.ACRO)

    run.cfg.params.setdefault("COM_ACRO_ALTH", 1)
    _fly(run, _takeoff_setup, step)
    _accuracy(run, "rate", "p_deg_s", RATE_STEP_DEG_S, "deg/s", 0.0)
    return run


def angle_step(cfg: SilConfig) -> Run:
    run = Run("angle-step", cfg)

    def step(p: Pilot) -> None:
        p.set(roll_rad=math.radians(ANGLE_STEP_DEG), pitch_rad=0.0, yaw_rate_rad_s=0.0, altitude_m=ALT_M)
        p.mode(NavState.ALTCTL)

    _fly(run, _takeoff_setup, step)
    _accuracy(run, "angle", "roll_deg", ANGLE_STEP_DEG, "deg", 0.0)
    return run


def position_hold(cfg: SilConfig) -> Run:
    run = Run("position-hold", cfg)
    gx, gy = POSITION_STEP
    dist0 = math.hypot(gx, gy)

    def extra(s: Sil, row: dict[str, float]) -> None:
        # progress along the step direction and 3-D distance to the goal
        row["progress"] = (row["x"] * gx + row["y"] * gy) / dist0
        row["pos_err"] = math.sqrt((row["x"] - gx) ** 2 + (row["y"] - gy) ** 2 + (row["z"] + ALT_M) ** 2)

    def step(p: Pilot) -> None:
        p.set(position_ned_m=(gx, gy, -ALT_M))

    _fly(run, _takeoff_setup, step, extra)
    _accuracy(run, "position", "pos_err", 0.0, "m", dist0)
    # rise/settle/overshoot on the progress along the step, not on the error
    target = _targets(cfg, "position")
    rise, settle, over = _step_metrics(run, "progress", 0.0, dist0, max(0.02 * dist0, target))
    run.metrics[2:5] = [Metric(run.name, "rise_time", rise, "s", None, None, "info"),
                        Metric(run.name, "settling_time", settle, "s", None, None, "info"),
                        Metric(run.name, "overshoot", over, "%", None, None, "info")]
    run.signal, run.setpoint = "pos_err", "0"
    return run


def _segment_distance(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    L2 = dx * dx + dy * dy
    u = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - (ax + u * dx), py - (ay + u * dy))


def trajectory(cfg: SilConfig) -> Run:
    run = Run("trajectory", cfg)
    pts = [(x, y, -ALT_M) for x, y in SQUARE]
    legs = [((0.0, 0.0), SQUARE[0])] + [(SQUARE[i], SQUARE[i + 1]) for i in range(len(SQUARE) - 1)]
    state = {"reached": -1, "finished": False, "flying": False}
    prog_sub = None

    def extra(s: Sil, row: dict[str, float]) -> None:
        nonlocal prog_sub
        if prog_sub is None:
            prog_sub = s.bus.subscription("mission_progress")
        pr = prog_sub.latest()
        if pr is not None:
            state["reached"] = max(state["reached"], pr.reached_index)
            state["finished"] = pr.finished
        gx, gy = SQUARE[-1]
        row["pos_err"] = math.sqrt((row["x"] - gx) ** 2 + (row["y"] - gy) ** 2 + (row["z"] + ALT_M) ** 2)
        # cross-track: distance to the nearest leg of the path (meaningful while flying the square)
        row["xtrack"] = min(_segment_distance(row["x"], row["y"], a, b) for a, b in legs)
        row["reached"] = state["reached"]
        row["flying"] = 1.0 if state["flying"] and not state["finished"] else 0.0

    def step(p: Pilot) -> None:
        p.mission(pts, SQUARE_ACCEPT_M)
        p.mode(NavState.AUTO_MISSION)
        state["flying"] = True

    _fly(run, _takeoff_setup, step, extra, until=lambda s: bool(state["finished"]), max_s=90.0)
    _accuracy(run, "position", "pos_err", 0.0, "m", math.hypot(*SQUARE[-1]))
    run.metrics[2:5] = []
    flying = [r for r in run.rows if r.get("flying")]
    xt = max((r["xtrack"] for r in flying), default=math.nan)
    _estimate_metrics(run, flying)
    t_fly = (flying[-1]["t"] - flying[0]["t"]) if flying else math.nan
    reached = int(max((r["reached"] for r in run.rows), default=-1)) + 1
    target = _targets(cfg, "position")
    run.metrics += [
        Metric(run.name, "cross_track_max", xt, "m", PAPER["position"], target),
        Metric(run.name, "waypoints_reached", reached, "", None, len(SQUARE), "higher"),
        Metric(run.name, "flight_time", t_fly, "s", None, None, "info"),
    ]
    run.signal, run.setpoint = "pos_err", "0"
    return run


def altitude_hold(cfg: SilConfig) -> Run:
    run = Run("altitude-hold", cfg)

    def step(p: Pilot) -> None:
        p.set(roll_rad=0.0, pitch_rad=0.0, yaw_rate_rad_s=0.0, altitude_m=ALT_M + ALT_STEP_M)
        p.mode(NavState.ALTCTL)

    _fly(run, _takeoff_setup, step)
    _accuracy(run, "altitude", "alt", ALT_M + ALT_STEP_M, "m", ALT_M)
    return run


RUNNERS: dict[str, Callable[[SilConfig], Run]] = {
    "rate-step": rate_step, "angle-step": angle_step, "position-hold": position_hold,
    "trajectory": trajectory, "altitude-hold": altitude_hold,
}


# --------------------------------------------------------------------------- output


def write_csv(run: Run, out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{run.name}_{run.cfg.profile}_{run.cfg.feedback}.csv"
    cols = list(run.rows[0].keys())
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(run.rows)
    return path


def write_plot(run: Run, out_dir: Path, baseline: Run | None = None) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{run.name}_{run.cfg.profile}_{run.cfg.feedback}.png"
    if run.name == "trajectory":
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        sq = [(0.0, 0.0)] + SQUARE
        ax1.plot([p[1] for p in sq], [p[0] for p in sq], "k--", lw=1, label="commanded path")
        ax1.plot([r["y"] for r in run.rows], [r["x"] for r in run.rows], lw=1.2, label=f"{run.cfg.profile}")
        if baseline is not None:
            ax1.plot([r["y"] for r in baseline.rows], [r["x"] for r in baseline.rows], lw=1, alpha=0.7,
                     label=f"{baseline.cfg.profile}")
        ax1.set_xlabel("east y (m)")
        ax1.set_ylabel("north x (m)")
        ax1.set_aspect("equal")
        ax1.legend(fontsize=8)
        ax1.set_title("Trajectory through the square (top view)")
        ax2.plot([r["t"] for r in run.rows], [r["alt"] for r in run.rows], label="altitude")
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("altitude (m)")
        ax2.legend(fontsize=8)
    else:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        t = [r["t"] - run.t_step for r in run.rows]
        ax.plot(t, [r[run.signal] for r in run.rows], label=f"{run.signal} ({run.cfg.profile})")
        if baseline is not None:
            ax.plot([r["t"] - baseline.t_step for r in baseline.rows], [r[baseline.signal] for r in baseline.rows],
                    alpha=0.7, label=f"{baseline.signal} ({baseline.cfg.profile})")
        ax.axhline(float(run.setpoint), color="k", ls="--", lw=1, label="setpoint")
        ax.axvspan(HOLD_S - WINDOW_S, HOLD_S, color="g", alpha=0.08, label="metric window")
        ax.set_xlabel("time after the step (s)")
        ax.set_ylabel(run.signal)
        ax.legend(fontsize=8)
    fig.suptitle(f"mavfc {run.name}: profile {run.cfg.profile}, feedback {run.cfg.feedback}, "
                 f"{run.cfg.rate_hz} Hz, seed {run.cfg.seed}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def compare_with_baseline(run: Run, base: Run) -> list[Metric]:
    """With truth feedback, `default` must be no worse than `paper` on every accuracy metric of the
    same experiment, and settle faster (the issue's target). With sensor feedback the comparison is
    reported for information: there the target is the paper's published figures."""
    out = []
    by_name = {m.metric: m for m in base.metrics}
    kind = "lower" if run.cfg.feedback == "truth" else "info"
    for m in run.metrics:
        b = by_name.get(m.metric)
        if b is None:
            continue
        if m.metric.endswith("_error_max") or m.metric == "cross_track_max":
            out.append(Metric(run.name, f"{m.metric}_vs_paper_profile", m.value, m.unit, None,
                              b.value if math.isfinite(b.value) else math.inf, kind))
        elif m.metric == "settling_time":
            out.append(Metric(run.name, "settling_vs_paper_profile", m.value, "s", None,
                              b.value if math.isfinite(b.value) else math.inf, kind))
    return out
