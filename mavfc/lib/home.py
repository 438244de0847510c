"""When and where home is set, as PX4's commander (``HomePosition.cpp``) does it, as a pure function.

* Home needs a valid local position (``xy_valid`` and ``z_valid``): without one nothing is set (an
  arming in ALTCTL before any aid keeps the previous home, or none).
* It is set the first time the local position is valid, and again at every arming, at the vehicle's
  position and heading then (PX4 records the heading as ``home_position.yaw``; Return lands facing
  it).
* Its geodetic part (lat, lon, AMSL) exists only once the estimate has a geodetic origin
  (``ref_*`` finite). A home set before that is kept locally (RTL, geofence work in NED) with NaN
  lat/lon, and completed when the origin appears: on the ground it is simply set again at the
  current position; in the air its local position is projected through the new origin (PX4's
  ``setInAirHomePosition``), so it stays where the vehicle took off.

A home without a geodetic part is never sent as HOME_POSITION (the encoder checks), so no client
ever sees NaN turned into INT32_MIN degrees.
"""

from __future__ import annotations

import math

from mavfc.frames import local_ned_to_global
from mavfc.msgs import HomePosition, VehicleLocalPosition


def has_origin(lpos: VehicleLocalPosition) -> bool:
    return math.isfinite(lpos.ref_lat_deg) and math.isfinite(lpos.ref_lon_deg) and math.isfinite(lpos.ref_alt_amsl_m)


def home_here(lpos: VehicleLocalPosition, now_us: int) -> HomePosition:
    """Home at the current position and heading (geodetic part NaN without an origin; yaw NaN
    when the estimate has no heading)."""
    ned = lpos.position_ned_m
    lat = lon = alt = math.nan
    if has_origin(lpos):
        lat, lon, alt = local_ned_to_global(ned, lpos.ref_lat_deg, lpos.ref_lon_deg, lpos.ref_alt_amsl_m)
    return HomePosition(now_us, now_us, lat, lon, alt, ned, True, lpos.heading_rad)


def update_home(home: HomePosition | None, lpos: VehicleLocalPosition | None, now_us: int, *, arming: bool,
                landed: bool) -> HomePosition | None:
    """The new home, or None to keep ``home`` as it is.

    ``arming``: the vehicle is arming now (home is reset there). ``landed``: on the ground, where a
    home still missing its geodetic part is simply set again at the current position."""
    if lpos is None or not (lpos.xy_valid and lpos.z_valid) or not all(math.isfinite(v) for v in lpos.position_ned_m):
        return None
    if arming or home is None:
        return home_here(lpos, now_us)
    if math.isfinite(home.lat_deg) or not has_origin(lpos):
        return None  # complete already, or nothing to complete it with yet
    if landed:
        return home_here(lpos, now_us)
    lat, lon, alt = local_ned_to_global(home.position_ned_m, lpos.ref_lat_deg, lpos.ref_lon_deg, lpos.ref_alt_amsl_m)
    return home._replace(timestamp_us=now_us, timestamp_sample_us=now_us, lat_deg=lat, lon_deg=lon, alt_amsl_m=alt)
