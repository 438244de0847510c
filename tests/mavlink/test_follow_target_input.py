"""FOLLOW_TARGET in (Follow Me): what reaches ``follow_target``, and what is dropped (counted, said
in a STATUSTEXT, never passed to the navigator)."""

from __future__ import annotations

import math

import pytest
from mavlink_harness import Gcs, Vehicle, dropped_then_recovers

from mavfc.mavlink_dialect import mavlink as M

NAN = math.nan
LAT, LON = 47.3977419, 8.5455938


def _target(lat: float = LAT, lon: float = LON, alt: float = 490.0, vel=(0.0, 0.0, 0.0), caps: int = 1):  # type: ignore[no-untyped-def]
    """What MAVSDK's follow_me sends: degE7, AMSL metres, only the position bit set."""
    return M.MAVLink_follow_target_message(1234, caps, int(round(lat * 1e7)), int(round(lon * 1e7)), alt, list(vel),
                                           [NAN] * 3, [1.0, NAN, NAN, NAN], [NAN] * 3, [NAN] * 3, 0)


def test_a_mavsdk_report_becomes_a_record_without_its_unmeasured_velocity(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("follow_target")
    gcs.send(_target())
    vehicle.step(2)
    r = sub.latest()
    assert r is not None
    assert r.lat_deg == pytest.approx(LAT, abs=1e-7) and r.lon_deg == pytest.approx(LON, abs=1e-7)
    assert r.alt_amsl_m == 490.0
    assert all(v != v for v in r.velocity_ned_m_s)  # bit 1 clear: MAVSDK's zeros are not a velocity
    assert 0 <= vehicle.now() - r.timestamp_sample_us <= 20_000  # stamped on arrival


def test_a_report_with_the_velocity_bit_carries_it(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("follow_target")
    gcs.send(_target(vel=(1.0, -2.0, 0.5), caps=0b11))
    vehicle.step(2)
    assert sub.latest().velocity_ned_m_s == (1.0, -2.0, 0.5)


BAD = [
    ("no position bit", _target(caps=0b10)),
    ("latitude out of range", _target(lat=91.0)),
    ("longitude out of range", _target(lon=-181.0)),
    ("absurd altitude", _target(alt=1e7)),
    ("infinite altitude", _target(alt=math.inf)),
    ("nan velocity", _target(vel=(NAN, 0.0, 0.0), caps=0b11)),
    ("absurd velocity", _target(vel=(500.0, 0.0, 0.0), caps=0b11)),
]


@pytest.mark.parametrize("name,msg", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_dropped_and_counted(vehicle: Vehicle, gcs: Gcs, name, msg) -> None:  # type: ignore[no-untyped-def]
    dropped_then_recovers(vehicle, gcs, msg, _target(), "follow_target", vehicle.mod.incoming.follow,
                          "FOLLOW_TARGET dropped")


def test_a_nan_altitude_is_a_report_without_altitude(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("follow_target")
    gcs.send(_target(alt=NAN))
    vehicle.step(2)
    r = sub.latest()
    assert r is not None and r.alt_amsl_m != r.alt_amsl_m


def test_our_own_report_echoed_back_is_ignored(vehicle: Vehicle) -> None:
    g = Gcs(vehicle.port, sysid=1, compid=1)
    try:
        sub = vehicle.bus.subscription("follow_target")
        g.send(_target())
        vehicle.step(2)
        assert sub.latest() is None and vehicle.mod.incoming.follow.accepted == 0
    finally:
        g.close()
