"""MANUAL_CONTROL and the offboard setpoint messages -> bus topics (MAVSDK's type masks, contract
section 5), including frame conversions."""

from __future__ import annotations

import math

import pytest
from mavlink_harness import Gcs, Vehicle

from mavfc import frames
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import offboard
from mavfc.msgs import HomePosition, OffboardLevel, VehicleAttitude, VehicleLocalPosition

NAN = float("nan")
REF = (47.397742, 8.545594, 488.0)


def _nan(v) -> bool:
    return all(math.isnan(x) for x in v)


def test_manual_control_scaling(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("manual_control_setpoint")
    gcs.send(M.MAVLink_manual_control_message(1, 500, -250, 750, -1000, 0))
    vehicle.step()
    m = sub.update()
    assert (m.pitch, m.roll, m.throttle, m.yaw) == (0.5, -0.25, 0.75, -1.0)
    gcs.send(M.MAVLink_manual_control_message(2, 500, 0, 0, 0, 0))  # for another vehicle
    vehicle.step()
    assert sub.update() is None


def _lp(v: Vehicle, pos=(10.0, -5.0, -20.0)) -> None:
    t = v.now()
    v.publish("vehicle_local_position", VehicleLocalPosition(t, t, pos, (0.0, 0.0, 0.0), heading_rad=math.pi / 2,
                                                             ref_lat_deg=REF[0], ref_lon_deg=REF[1],
                                                             ref_alt_amsl_m=REF[2]))
    v.publish("vehicle_attitude", VehicleAttitude(t, t, frames.q_from_euler(0, 0, math.pi / 2)))
    v.publish("home_position", HomePosition(t, t, REF[0], REF[1], REF[2]))


def test_mavsdk_position_and_velocity_masks(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("offboard_setpoint")
    _lp(vehicle)
    send = gcs.send
    # set_position_ned: 0x9F8
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2552, 1, 2, -3, 0, 0, 0, 0, 0, 0, 0.5, 0))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.POSITION and sp.position_ned_m == (1, 2, -3) and sp.yaw_rad == 0.5
    assert _nan(sp.velocity_ned_m_s) and _nan(sp.acceleration_ned_m_s2) and math.isnan(sp.yaw_rate_rad_s)
    # set_velocity_ned: 0x9C7
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2503, 0, 0, 0, 1, -1, 0.5, 0, 0, 0, 0.1, 0))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.VELOCITY and sp.velocity_ned_m_s == (1, -1, 0.5) and _nan(sp.position_ned_m)
    # set_velocity_body: BODY_NED, 0x5C7, yaw rate; heading is +90 deg so forward = east
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 8, 1479, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0.3))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.VELOCITY and math.isnan(sp.yaw_rad) and sp.yaw_rate_rad_s == pytest.approx(0.3)
    assert sp.velocity_ned_m_s == pytest.approx((0.0, 2.0, 0.0), abs=1e-9)
    # set_acceleration_ned: 0xC3F -> velocity level with only acceleration
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 3135, 0, 0, 0, 0, 0, 0, 0.1, 0.2, 0.3, 0, 0))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.VELOCITY and sp.acceleration_ned_m_s2 == pytest.approx((0.1, 0.2, 0.3))
    assert _nan(sp.velocity_ned_m_s)
    # LOCAL_OFFSET_NED: relative to the current position
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 7, 2552, 1, 1, -1, 0, 0, 0, 0, 0, 0, 0, 0))
    vehicle.step()
    assert sub.update().position_ned_m == pytest.approx((11.0, -4.0, -21.0))
    # all ignored: refused
    send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0xFFF, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    vehicle.step()
    assert sub.update() is None


@pytest.mark.parametrize("frame,alt,expect_d", [(0, 500.0, -12.0), (5, 500.0, -12.0), (3, 12.0, -12.0),
                                                (6, 12.0, -12.0)])
def test_global_int_frames(vehicle: Vehicle, gcs: Gcs, frame: int, alt: float, expect_d: float) -> None:
    sub = vehicle.bus.subscription("offboard_setpoint")
    _lp(vehicle)
    lat, lon = 47.398742, 8.546594
    gcs.send(M.MAVLink_set_position_target_global_int_message(0, 1, 1, frame, 2552, int(lat * 1e7), int(lon * 1e7),
                                                              alt, 0, 0, 0, 0, 0, 0, 1.0, 0))
    vehicle.step()
    sp = sub.update()
    n, e, d = frames.global_to_local_ned(lat, lon, REF[2] - expect_d, *REF)
    assert sp.level == OffboardLevel.POSITION
    assert sp.position_ned_m == pytest.approx((n, e, expect_d), abs=0.02)
    assert 100 < sp.position_ned_m[0] < 120 and 70 < sp.position_ned_m[1] < 80


def test_global_needs_an_origin(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("offboard_setpoint")
    gcs.send(M.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 2552, 473977420, 85455940,
                                                              10, 0, 0, 0, 0, 0, 0, 0, 0))
    vehicle.step()
    assert sub.update() is None


def test_attitude_and_rates(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("offboard_setpoint")
    q = frames.q_from_euler(0.1, -0.2, 1.0)
    gcs.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [2 * x for x in q], 0, 0, 0, 0.6))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.ATTITUDE and sp.thrust_norm == pytest.approx(0.6)
    assert sp.q_wxyz == pytest.approx(q, abs=1e-6)  # normalised
    assert _nan(sp.rates_frd_rad_s)
    # set_attitude_rate: mask 128 and q = 0 (must not be normalised / refused)
    gcs.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 128, [0, 0, 0, 0], 0.1, -0.2, 0.3, 0.5))
    vehicle.step()
    sp = sub.update()
    assert sp.level == OffboardLevel.RATES and sp.rates_frd_rad_s == pytest.approx((0.1, -0.2, 0.3))
    assert sp.thrust_norm == 0.5


def test_decoders_directly() -> None:
    class Msg:
        def __init__(self, **kw):
            self.__dict__.update(kw)

    base = dict(x=1.0, y=2.0, z=3.0, vx=0.0, vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=0.0, yaw_rate=0.0)
    sp, err = offboard.decode_local_ned(Msg(type_mask=0x9F8, coordinate_frame=21, **base), 0, None, NAN)
    assert sp is None and "frame" in err
    sp, err = offboard.decode_local_ned(Msg(type_mask=0x9F8, coordinate_frame=9, **base), 0, None, 0.0)
    assert sp is None and "position estimate" in err
    sp, err = offboard.decode_local_ned(Msg(type_mask=0x9FB, coordinate_frame=1, **base), 5, None, NAN)
    assert sp.level == OffboardLevel.POSITION and _nan(sp.position_ned_m[:2]) and sp.position_ned_m[2] == 3.0
    sp, err = offboard.decode_attitude_target(
        Msg(type_mask=0x80 | 0x01, q=[0, 0, 0, 0], body_roll_rate=0, body_pitch_rate=0, body_yaw_rate=0,
            thrust=0.5), 0)
    assert sp is None and "three" in err
