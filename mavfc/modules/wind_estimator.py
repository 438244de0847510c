"""Wind estimator: horizontal wind from the rotors' drag (PX4 EKF2's drag fusion, as its own module).

TRIGGER: vehicle_local_position. SUBSCRIBES: vehicle_attitude, vehicle_status, vehicle_land_detected.
PUBLISHES: vehicle_wind. PARAMS: EKF2_DRAG_CTRL, EKF2_MCOEF, EKF2_WIND_NSD, EKF2_DRAG_NOISE (PX4's names).

The maths is :mod:`mavfc.lib.wind_estimator`. Why a module of its own rather than two more states in
the ESKF: nothing in the control loop uses the wind, so it stays out of the 1 kHz filter (and works
the same behind either estimation strategy, which both publish the bias-corrected kinematic
acceleration it needs); PX4's EKF2 only estimates wind when drag fusion is switched on, ours is on by
default because QGroundControl shows it and MAVSDK reads it.

Rules around the filter:

* **only in flight**: armed, not landed, no ground contact, horizontal estimate valid. On the
  ground the legs, not drag, hold the vehicle: the window in progress is dropped;
* **means over a window** (0.1 s): the acceleration and velocity are averaged and rotated into the
  body frame with the window's middle attitude, one measurement per window, so the filter sees the
  drag, not the IMU noise, and the loop pays six additions per sample;
* **the estimate ages**: between fusions the covariance grows at ``EKF2_WIND_NSD``; on the ground
  the last estimate goes out once a second with its grown covariance, so a wind learnt an hour ago
  is not reported as certain. With ``EKF2_DRAG_CTRL`` 0 nothing is published (WIND_COV stops);
* **a landing's last seconds are undone**: between touchdown and the land detector's verdict
  (``LNDMC_TRIG_TIME`` of stillness, 1 s by default, plus the thrust ramp-down) the legs hold the
  vehicle against the wind, and the windows of that time read a calm that is not there; when the
  vehicle is declared landed the estimate goes back to the one of ``ROLLBACK_US`` (3 s) before;
* **variability** (WIND_COV ``var_horiz``): each window's wind solved on its own, low-passed at
  1 Hz, RMS about the estimate over ~10 s: how gusty it is.

``EKF2_MCOEF`` is the airframe's: the specific force per m/s of air speed along the rotor plane
(PX4's, 0.15 1/s by default; SIL sets the simulated airframe's own, ``sim.sil.site_params``). On a
real vehicle fit it to a flight's log with ``mavfc-gcs drag LOG.ulg`` (legs in several directions).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from mavfc.frames import GRAVITY_M_S2
from mavfc.lib.wind_estimator import DragWindEstimator, Mat2, body_terms
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import VehicleWind
from mavfc.params import Param

WINDOW_US = 100_000  # one drag measurement per 0.1 s (10 Hz)
AGE_PUBLISH_US = 1_000_000  # not flying: the aged estimate once a second
ROLLBACK_US = 3_000_000  # at a landing, back to the estimate of this long before (see the docstring)
_GATE_SIGMA = 5.0
_LP_TAU_S = 1.0 / (2.0 * math.pi)  # 1 Hz low-pass of the per-window wind (WIND_COV var_horiz)
_RMS_TAU_S = 10.0
_MIN_DET = 0.5  # solve a window on its own only below ~45 deg of tilt

Vec2 = tuple[float, float]


class WindEstimatorModule(Module):
    NAME = "wind_estimator"
    TRIGGER = "vehicle_local_position"
    SUBSCRIBES = ("vehicle_attitude", "vehicle_status", "vehicle_land_detected")
    PUBLISHES = ("vehicle_wind",)
    PARAMS = (
        Param("EKF2_DRAG_CTRL", 1, 0, 1, "int", "", "Wind from rotor drag: 0 off, 1 on (PX4's default 0; ours "
              "on: it only informs the ground station)"),
        Param("EKF2_MCOEF", 0.15, 0.01, 1.0, unit="1/s", description="Momentum drag coefficient: body x/y "
              "specific force per m/s of air speed along the rotor plane"),
        Param("EKF2_WIND_NSD", 0.05, 1e-4, 1.0, unit="m/s^2/rtHz", description="Process noise of the wind "
              "(random walk)"),
        Param("EKF2_DRAG_NOISE", 0.01, 1e-4, 10.0, unit="(m/s^2)^2", description="Variance of one drag "
              "measurement: the 0.1 s mean of the accelerometer's x/y (PX4's 2.5 is per raw sample)"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._lpos_sub = self.sub("vehicle_local_position")
        self._att_sub = self.sub("vehicle_attitude")
        self._status_sub = self.sub("vehicle_status")
        self._land_sub = self.sub("vehicle_land_detected")
        self._pub = self.pub("vehicle_wind")
        self.est: DragWindEstimator | None = None
        self._on = False
        self._clear_window()
        self._last_predict_us = -1  # sample time the covariance was last aged to
        self._history: deque[tuple[int, Any]] = deque(maxlen=2 * ROLLBACK_US // WINDOW_US)  # (t, snapshot)
        self._was_flying = False
        self._last_pub_us = -1
        self._lp: tuple[float, float] | None = None  # 1 Hz low-pass of the per-window wind
        self._ms = 0.0  # running mean square of (low-passed - estimate)

    def on_params(self) -> None:
        p = self.p
        args = (p("EKF2_MCOEF"), p("EKF2_WIND_NSD"), p("EKF2_DRAG_NOISE"), _GATE_SIGMA)
        if self.est is None:
            self.est = DragWindEstimator(*args)
        else:
            self.est.configure(*args)  # a new coefficient or noise keeps what was learnt
        self._on = bool(p("EKF2_DRAG_CTRL"))
        if not self._on:
            self._clear_window()

    def _clear_window(self) -> None:
        self._n = 0
        self._start_us = -1
        self._sum = [0.0] * 6  # acceleration NED, velocity NED
        self._q_mid: tuple[float, float, float, float] | None = None

    def _flying(self) -> bool:
        st, land = self._status_sub.latest(), self._land_sub.latest()
        return (st is not None and st.armed and land is not None and not land.landed
                and not land.ground_contact)

    def run(self) -> None:
        """Per sample only sums (this runs at EST_POS_RATE_HZ in the loop); the rotation into the
        body frame is done once per window, with the attitude of the window's middle sample (the
        error is second order in the attitude's change over 0.1 s)."""
        lp = self._lpos_sub.latest()
        if not self._on or lp is None:
            return
        t = lp.timestamp_sample_us
        if self._n == 0 and not (lp.xy_valid and self._flying()):  # checked when a window opens and closes
            self._start_us = -1
            self._on_ground_again(t)
            self._age(t)
            return
        self._was_flying = True
        if self._start_us < 0:
            self._start_us = t
        a, v, s = lp.acceleration_ned_m_s2, lp.velocity_ned_m_s, self._sum
        s[0] += a[0]
        s[1] += a[1]
        s[2] += a[2]
        s[3] += v[0]
        s[4] += v[1]
        s[5] += v[2]
        self._n += 1
        age = t - self._start_us
        if self._q_mid is None and age >= WINDOW_US // 2:
            att = self._att_sub.latest()
            self._q_mid = att.q_wxyz if att is not None else (math.nan,) * 4  # type: ignore[assignment]
        if age < WINDOW_US:
            return
        n, q = float(self._n), self._q_mid
        flying = lp.xy_valid and self._flying()
        self._clear_window()
        self._start_us = t  # back to back: the next window is the samples after this one
        if not flying or q is None:
            return  # landed, or the estimate lost, within the window: dropped
        fx, fy, vx, vy, c = body_terms(q, (s[0] / n, s[1] / n, s[2] / n), (s[3] / n, s[4] / n, s[5] / n),
                                       GRAVITY_M_S2)
        self._fuse(t, (fx, fy), (vx, vy), c)  # a non-finite window is refused there, and counted

    def _on_ground_again(self, t: int) -> None:
        """The first sample after a flight ended by a landing: undo its last ROLLBACK_US."""
        if not self._was_flying:
            return
        self._was_flying = False
        land = self._land_sub.latest()
        if self.est is None or not self._history or land is None or not (land.landed or land.ground_contact):
            return  # not a landing (disarmed in the air, the estimate lost): nothing to undo
        older = [snap for ts, snap in self._history if ts <= t - ROLLBACK_US]
        self.est.restore(older[-1] if older else self._history[0][1])
        self._history.clear()
        self._last_pub_us = -1  # out at once

    def _predict_to(self, t: int) -> float:
        """Age the estimate to ``t``; the seconds it aged (one window's before the first call)."""
        est = self.est
        assert est is not None
        dt = WINDOW_US * 1e-6 if self._last_predict_us < 0 else (t - self._last_predict_us) * 1e-6
        if self._last_predict_us >= 0:
            est.predict(dt)
        self._last_predict_us = t
        return dt

    def _fuse(self, t: int, drag: Vec2, vel_body: Vec2, c_ne: Mat2) -> None:
        est = self.est
        assert est is not None
        dt = self._predict_to(t)
        if est.fuse(drag, vel_body, c_ne):
            self._history.append((t, est.snapshot()))
            self._variability(dt, drag, vel_body, c_ne)
            self._publish(t)

    def _age(self, t: int) -> None:
        """Not flying: once a second, the last estimate with the covariance it has grown since."""
        if self.est is not None and self.est.fused and t - self._last_pub_us >= AGE_PUBLISH_US:
            self._predict_to(t)
            self._publish(t)

    def _publish(self, t: int) -> None:
        est = self.est
        assert est is not None
        self._last_pub_us = t
        self._pub.publish(VehicleWind(self.clock.now_us(), t, est.wind_ne, est.variance_ne, math.sqrt(self._ms),
                                      est.fused, est.rejected))

    def _variability(self, dt: float, drag: Vec2, vel_body: Vec2, c_ne: Mat2) -> None:
        """The window's wind on its own (C w = f / c + R^T v), low-passed at 1 Hz; its RMS about the estimate."""
        est = self.est
        assert est is not None
        c00, c01, c10, c11 = c_ne
        det = c00 * c11 - c01 * c10
        if not det > _MIN_DET:
            return
        z0, z1 = drag[0] / est.c + vel_body[0], drag[1] / est.c + vel_body[1]
        w = ((c11 * z0 - c01 * z1) / det, (-c10 * z0 + c00 * z1) / det)
        if self._lp is None:
            self._lp = est.wind_ne
        a = dt / (dt + _LP_TAU_S)
        lpn, lpe = self._lp
        lpn, lpe = lpn + a * (w[0] - lpn), lpe + a * (w[1] - lpe)
        self._lp = (lpn, lpe)
        wn, we = est.wind_ne
        e2 = (lpn - wn) ** 2 + (lpe - we) ** 2
        b = dt / (dt + _RMS_TAU_S)
        self._ms += b * (e2 - self._ms)
