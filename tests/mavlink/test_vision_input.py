"""VISION_POSITION_ESTIMATE / ODOMETRY in: what reaches ``vehicle_visual_odometry``, and what is
dropped (counted, never passed to the estimator)."""

from __future__ import annotations

import math

import pytest
from mavlink_harness import Gcs, Vehicle, dropped_then_recovers

from mavfc import frames
from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import VISION_VELOCITY_BODY_FRD, VISION_VELOCITY_LOCAL_NED

NAN = math.nan
COV_UNKNOWN = [NAN] + [0.0] * 20


def _cov(pos_var: float, ang_var: float = 0.01) -> list[float]:
    c = [0.0] * 21
    for i in (0, 6, 11):
        c[i] = pos_var
    for i in (15, 18, 20):
        c[i] = ang_var
    return c


def _odometry(x=1.0, y=2.0, z=-3.0, q=(1.0, 0.0, 0.0, 0.0), frame=M.MAV_FRAME_LOCAL_NED, cov=None, quality=100,
              vel=(NAN, NAN, NAN), child=M.MAV_FRAME_BODY_FRD, vel_cov=None, reset=0):
    return M.MAVLink_odometry_message(0, frame, child, x, y, z, list(q), *vel, NAN, NAN, NAN,
                                      cov or COV_UNKNOWN, vel_cov or COV_UNKNOWN, reset, M.MAV_ESTIMATOR_TYPE_VISION,
                                      quality)


@pytest.fixture
def rig(vehicle: Vehicle, gcs: Gcs):  # type: ignore[no-untyped-def]
    return vehicle, gcs


def test_vision_position_estimate_becomes_a_record(rig) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    sub = v.bus.subscription("vehicle_visual_odometry")
    g.send(M.MAVLink_vision_position_estimate_message(0, 1.0, -2.0, -1.5, 0.05, -0.02, 1.2, _cov(0.0004)))
    v.step(2)
    r = sub.latest()
    assert r is not None and r.position_ned_m == (1.0, -2.0, -1.5)
    assert r.q_wxyz == pytest.approx(frames.q_from_euler(0.05, -0.02, 1.2))
    assert r.position_variance_m2 == pytest.approx(0.0004)
    assert 0 <= v.now() - r.timestamp_sample_us <= 20_000  # stamped on arrival (EKF2_EV_DELAY is the latency)


@pytest.mark.parametrize("frame", [M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_FRD])
def test_odometry_in_both_px4_pose_frames(rig, frame) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    sub = v.bus.subscription("vehicle_visual_odometry")
    q = frames.q_from_euler(0.0, 0.0, -0.7)
    g.send(_odometry(q=q, frame=frame))
    v.step(2)
    r = sub.latest()
    assert r is not None and r.position_ned_m == (1.0, 2.0, -3.0) and r.q_wxyz == pytest.approx(q)
    assert math.isnan(r.position_variance_m2)  # unknown: the estimator uses EKF2_EVP_NOISE


BAD = [
    ("nan position", M.MAVLink_vision_position_estimate_message(0, NAN, 0.0, 0.0, 0.0, 0.0, 0.0, COV_UNKNOWN)),
    ("inf position", _odometry(z=math.inf)),
    ("absurd position", _odometry(x=3e5)),
    ("negative covariance", M.MAVLink_vision_position_estimate_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, _cov(-1.0))),
    ("inf covariance", _odometry(cov=_cov(math.inf))),
    ("absurd covariance", _odometry(cov=_cov(1e9))),
    ("nan in covariance", _odometry(cov=[0.01] * 5 + [NAN] * 16)),
    ("partial attitude", M.MAVLink_vision_position_estimate_message(0, 0.0, 0.0, 0.0, NAN, 0.0, 0.0, COV_UNKNOWN)),
    ("non-unit quaternion", _odometry(q=(2.0, 0.0, 0.0, 0.0))),
    ("partial quaternion", _odometry(q=(1.0, NAN, 0.0, 0.0))),
    ("unsupported frame", _odometry(frame=M.MAV_FRAME_LOCAL_ENU)),
    ("failed odometry", _odometry(quality=-1)),
]


@pytest.mark.parametrize("name,msg", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_dropped_and_counted(rig, name, msg) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    dropped_then_recovers(v, g, msg, _odometry(), "vehicle_visual_odometry", v.mod.incoming.vision, "dropped")


def test_our_own_odometry_echoed_back_is_ignored(vehicle: Vehicle) -> None:
    g = Gcs(vehicle.port, sysid=1, compid=1)
    try:
        sub = vehicle.bus.subscription("vehicle_visual_odometry")
        g.send(_odometry())
        vehicle.step(2)
        assert sub.latest() is None and vehicle.mod.incoming.vision.accepted == 0
    finally:
        g.close()


@pytest.mark.parametrize("child,frame_code", [(M.MAV_FRAME_BODY_FRD, VISION_VELOCITY_BODY_FRD),
                                              (M.MAV_FRAME_LOCAL_NED, VISION_VELOCITY_LOCAL_NED),
                                              (M.MAV_FRAME_LOCAL_FRD, VISION_VELOCITY_LOCAL_NED)])
def test_odometry_velocity_and_reset_counter_are_carried(rig, child, frame_code) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    sub = v.bus.subscription("vehicle_visual_odometry")
    g.send(_odometry(vel=(0.5, -0.25, 0.1), child=child, vel_cov=_cov(0.0025), reset=3))
    v.step(2)
    r = sub.latest()
    assert r is not None and r.velocity_m_s == pytest.approx((0.5, -0.25, 0.1)) and r.velocity_frame == frame_code
    assert r.velocity_variance_m2_s2 == pytest.approx(0.0025) and r.reset_counter == 3


def test_a_vio_velocity_without_position_is_accepted(rig) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    sub = v.bus.subscription("vehicle_visual_odometry")
    g.send(_odometry(x=NAN, y=NAN, z=NAN, q=(NAN, NAN, NAN, NAN), vel=(1.0, 0.0, 0.0)))
    v.step(2)
    r = sub.latest()
    assert r is not None and all(math.isnan(c) for c in r.position_ned_m) and r.velocity_m_s == (1.0, 0.0, 0.0)
    assert math.isnan(r.velocity_variance_m2_s2)


BAD_VELOCITY = [
    ("partial velocity", dict(vel=(1.0, NAN, 0.0))),
    ("inf velocity", dict(vel=(math.inf, 0.0, 0.0))),
    ("absurd velocity", dict(vel=(0.0, 500.0, 0.0))),
    ("unsupported velocity frame", dict(vel=(1.0, 0.0, 0.0), child=M.MAV_FRAME_LOCAL_ENU)),
    ("negative velocity covariance", dict(vel=(1.0, 0.0, 0.0), vel_cov=_cov(-1.0))),
    ("absurd velocity covariance", dict(vel=(1.0, 0.0, 0.0), vel_cov=_cov(1e6))),
]


@pytest.mark.parametrize("name,kw", BAD_VELOCITY, ids=[b[0] for b in BAD_VELOCITY])
def test_a_bad_velocity_is_left_out_and_the_pose_kept(rig, name, kw) -> None:  # type: ignore[no-untyped-def]
    v, g = rig
    sub = v.bus.subscription("vehicle_visual_odometry")
    g.send(_odometry(**kw))
    texts = [m.text for m in g.collect(v, 5) if m.get_type() == "STATUSTEXT"]
    r = sub.latest()
    assert r is not None and r.position_ned_m == (1.0, 2.0, -3.0)  # the pose still reaches the estimator
    assert all(math.isnan(c) for c in r.velocity_m_s)  # the velocity does not
    assert any("velocity ignored" in t for t in texts)
