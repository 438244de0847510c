"""SIM_STATE from a :class:`~mavfc.hal.base.TruthState`: ground truth on the MAVLink links, from the
simulator's own component, so any client can judge the autopilot's estimate (``mavfc sil`` and
``mavfc run --emulate``; a real vehicle has no truth and sends none)."""

from __future__ import annotations

from typing import Any

from mavfc.frames import euler_from_q, local_ned_to_global, q_rotate_inv
from mavfc.hal.base import TruthState
from mavfc.mavlink_dialect import mavlink as M

SIM_COMPID = 51  # MAV_COMP_ID_USER27: the simulator's own component (not the autopilot's 1)
SIM_STATE_HZ = 50.0
GRAVITY = 9.80665


def sim_state_message(truth: TruthState) -> Any:
    q = truth.q_wxyz
    roll, pitch, yaw = euler_from_q(q)
    a = truth.acceleration_ned_m_s2
    fx, fy, fz = q_rotate_inv(q, (a[0], a[1], a[2] - GRAVITY))  # specific force, body FRD
    lat, lon, alt = local_ned_to_global(truth.position_ned_m, truth.ref_lat_deg, truth.ref_lon_deg,
                                        truth.ref_alt_amsl_m)
    vn, ve, vd = truth.velocity_ned_m_s
    p, qr, r = truth.rates_frd_rad_s
    return M.MAVLink_sim_state_message(
        q[0], q[1], q[2], q[3], roll, pitch, yaw, fx, fy, fz, p, qr, r, lat, lon, alt, 0.0, 0.0, vn, ve, vd,
        int(round(lat * 1e7)), int(round(lon * 1e7)))
