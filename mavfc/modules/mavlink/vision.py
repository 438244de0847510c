"""External vision / motion capture in: VISION_POSITION_ESTIMATE (102) and ODOMETRY (331) become
``vehicle_visual_odometry`` records, which the combined estimator fuses per ``EKF2_EV_CTRL`` (with
``EKF2_EV_DELAY``, ``EKF2_EVP_NOISE``, ``EKF2_EVA_NOISE``): indoor flight without GPS.

What is accepted, as PX4's receiver takes it:

* **VISION_POSITION_ESTIMATE**: x, y, z in the local NED frame, roll/pitch/yaw (body FRD), the
  pose covariance (upper triangle of the 6x6 x, y, z, roll, pitch, yaw matrix; ``[0]`` NaN means
  "unknown", and the estimator then uses ``EKF2_EVP_NOISE``).
* **ODOMETRY**: ``frame_id`` LOCAL_NED or LOCAL_FRD (PX4's two pose frames). An FRD pose is taken
  as the local frame as it is: fuse the vision yaw (``EKF2_EV_CTRL`` bit 3, the default) so the
  estimate's heading follows that frame, and switch the magnetometer off (``ATT_MAG_EN`` = 0)
  unless the rig's x axis points north. The quaternion (body FRD in that frame) may be all NaN
  (no attitude); ``quality`` -1 ("odometry failed") is dropped. The **velocity** (vx, vy, vz) is
  in ``child_frame_id``: BODY_FRD (the estimator rotates it with its own attitude), or LOCAL_NED /
  LOCAL_FRD (the pose's frame), as PX4's receiver takes it; ``velocity_covariance[0]`` NaN is
  "unknown" (``EKF2_EVV_NOISE``); it is fused per ``EKF2_EV_CTRL`` bit 2. A velocity that is
  partly given, not finite, beyond 100 m/s, with a bad covariance or in another frame is left out
  (the pose is still used) and said in the STATUSTEXT. ``reset_counter`` is carried: when it
  changes, the estimator jumps to the new vision frame and held setpoints move with it
  (:mod:`mavfc.modules.ekf`).

The sample time is the arrival time on our clock; the pipeline's latency is ``EKF2_EV_DELAY``
(no timesync offset is applied to the sender's ``usec``).

**Validation** (bad input never reaches the estimator, and the vehicle keeps flying): a position
that is not finite or beyond 100 km, a finite but non-unit quaternion, an attitude that is only
partly given, a covariance diagonal that is negative, not finite or absurd (position sigma over
100 m, angle sigma over 10 rad), an unsupported frame: the message is dropped, counted by reason in
:attr:`VisionInput.dropped`, and a rate-limited STATUSTEXT says why. Our own messages echoed back
by a router (our sysid and compid) are ignored.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Protocol

from mavfc import frames
from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import VISION_VELOCITY_BODY_FRD, VISION_VELOCITY_LOCAL_NED, VehicleVisualOdometry

MAX_POSITION_M = 100_000.0
MAX_POSITION_VAR_M2 = 100.0 ** 2
MAX_ANGLE_VAR_RAD2 = 10.0 ** 2
MAX_SPEED_M_S = 100.0
MAX_SPEED_VAR = 10.0 ** 2
_VEL_FRAMES = {M.MAV_FRAME_BODY_FRD: VISION_VELOCITY_BODY_FRD, M.MAV_FRAME_LOCAL_NED: VISION_VELOCITY_LOCAL_NED,
               M.MAV_FRAME_LOCAL_FRD: VISION_VELOCITY_LOCAL_NED}
_VEL_DIAG = (0, 6, 11)  # vx, vy, vz in the 21-element upper triangle of the 6x6 twist covariance
_POSE_FRAMES = {M.MAV_FRAME_LOCAL_NED: "NED", M.MAV_FRAME_LOCAL_FRD: "FRD"}
_NAN4 = (math.nan, math.nan, math.nan, math.nan)
_DIAG = (0, 6, 11, 15, 18, 20)  # x, y, z, roll, pitch, yaw in the 21-element upper triangle


class VisionHost(Protocol):
    sysid: int
    compid: int

    def now_us(self) -> int: ...
    def publish(self, topic: str, msg: Any) -> None: ...
    def reject(self, key: str, text: str) -> None: ...


class DecodedInput:
    """What every decoded sensor-like input shares (this one, the rangefinder's, Follow Me's): our
    own messages echoed back by a router are ignored; a message the decoder refuses is counted by
    reason in :attr:`dropped` and said in a rate-limited STATUSTEXT (``KEY``); a good one is
    counted in :attr:`accepted` and published on ``TOPIC``."""

    TOPIC: ClassVar[str] = ""
    KEY: ClassVar[str] = ""

    def __init__(self, host: VisionHost) -> None:
        self.h = host
        self.accepted = 0
        self.dropped: dict[str, int] = {}

    def own(self, msg: Any) -> bool:
        return msg.get_srcSystem() == self.h.sysid and msg.get_srcComponent() == self.h.compid

    def drop(self, reason: str, text: str) -> None:
        self.dropped[reason] = self.dropped.get(reason, 0) + 1
        self.h.reject(self.KEY, text)

    def take(self, what: str, rec: Any) -> None:
        """``rec``: the decoded record, or why the message is dropped."""
        if isinstance(rec, str):
            self.drop(rec, f"{what} dropped: {rec}")
            return
        self.accepted += 1
        self.h.publish(self.TOPIC, rec)


def position_variance(cov: Any) -> float | str:
    """The largest position variance of a pose covariance (NaN: unknown), or why it is refused."""
    if cov is None or len(cov) < 21 or math.isnan(cov[0]):
        return math.nan
    diag = [float(cov[i]) for i in _DIAG]
    if not all(math.isfinite(v) and v >= 0.0 for v in diag):
        return "covariance not finite or negative"
    if max(diag[:3]) > MAX_POSITION_VAR_M2 or max(diag[3:]) > MAX_ANGLE_VAR_RAD2:
        return "covariance absurd"
    return max(diag[:3])


def _position(x: float, y: float, z: float) -> tuple[float, float, float] | str:
    p = (float(x), float(y), float(z))
    if not all(math.isfinite(v) for v in p):
        return "position not finite"
    if max(abs(v) for v in p) > MAX_POSITION_M:
        return "position absurd"
    return p


def decode_vision_position_estimate(msg: Any, now_us: int) -> VehicleVisualOdometry | str:
    """A record, or why the message is refused."""
    pos = _position(msg.x, msg.y, msg.z)
    if isinstance(pos, str):
        return pos
    var = position_variance(getattr(msg, "covariance", None))
    if isinstance(var, str):
        return var
    eul = (float(msg.roll), float(msg.pitch), float(msg.yaw))
    finite = [math.isfinite(a) for a in eul]
    if any(finite) and not all(finite):
        return "attitude partly given"
    if all(finite) and max(abs(a) for a in eul) > 4.0 * math.pi:
        return "attitude absurd"
    q = frames.q_from_euler(*eul) if all(finite) else _NAN4
    return VehicleVisualOdometry(now_us, now_us, pos, q, var)


def odometry_velocity(msg: Any) -> tuple[tuple[float, float, float], int, float] | None | str:
    """ODOMETRY's velocity as (vector, VISION_VELOCITY_* frame, variance or NaN); None when it
    carries none (all NaN); or why it is left out."""
    v = (float(msg.vx), float(msg.vy), float(msg.vz))
    if all(math.isnan(c) for c in v):
        return None
    if not all(math.isfinite(c) for c in v):
        return "velocity partly given or not finite"
    if max(abs(c) for c in v) > MAX_SPEED_M_S:
        return "velocity absurd"
    frame = _VEL_FRAMES.get(int(msg.child_frame_id))
    if frame is None:
        return f"velocity frame {int(msg.child_frame_id)} not supported (BODY_FRD, LOCAL_NED or LOCAL_FRD)"
    cov = msg.velocity_covariance
    var = math.nan
    if cov is not None and len(cov) >= 21 and not math.isnan(cov[0]):
        diag = [float(cov[i]) for i in _VEL_DIAG]
        if not all(math.isfinite(d) and d >= 0.0 for d in diag):
            return "velocity covariance not finite or negative"
        if max(diag) > MAX_SPEED_VAR:
            return "velocity covariance absurd"
        var = max(diag)
    return v, frame, var


def decode_odometry(msg: Any, now_us: int) -> VehicleVisualOdometry | str:
    if int(msg.frame_id) not in _POSE_FRAMES:
        return f"frame {int(msg.frame_id)} not supported (LOCAL_NED or LOCAL_FRD)"
    if int(msg.quality) == -1:
        return "odometry failed (quality -1)"
    if all(math.isnan(float(c)) for c in (msg.x, msg.y, msg.z)):
        pos: tuple[float, float, float] | str = (math.nan, math.nan, math.nan)  # no position (a VIO's velocity)
    else:
        pos = _position(msg.x, msg.y, msg.z)
    if isinstance(pos, str):
        return pos
    var = position_variance(msg.pose_covariance)
    if isinstance(var, str):
        return var
    q = tuple(float(c) for c in msg.q)
    if all(math.isnan(c) for c in q):
        q = _NAN4
    elif not all(math.isfinite(c) for c in q):
        return "quaternion partly given"
    else:
        n = math.sqrt(sum(c * c for c in q))
        if abs(n - 1.0) > 0.1:
            return "quaternion not unit"
        q = tuple(c / n for c in q)
    reset = int(getattr(msg, "reset_counter", 0))
    return VehicleVisualOdometry(now_us, now_us, pos, q, var, reset_counter=reset)  # type: ignore[arg-type]


class VisionInput(DecodedInput):
    """The two handlers and their counters (``accepted``, ``dropped`` by reason)."""

    TOPIC = "vehicle_visual_odometry"
    KEY = "vision"

    def on_vision_position_estimate(self, link: Any, msg: Any) -> None:
        if not self.own(msg):
            self.take("VISION_POSITION_ESTIMATE", decode_vision_position_estimate(msg, self.h.now_us()))

    def on_odometry(self, link: Any, msg: Any) -> None:
        if self.own(msg):
            return
        rec = decode_odometry(msg, self.h.now_us())
        if not isinstance(rec, str):
            vel = odometry_velocity(msg)
            if isinstance(vel, str):  # the pose is still good: the velocity alone is left out, and said
                self.drop(vel, f"ODOMETRY velocity ignored: {vel}")
            elif vel is not None:
                rec = rec._replace(velocity_m_s=vel[0], velocity_frame=vel[1], velocity_variance_m2_s2=vel[2])
        self.take("ODOMETRY", rec)
