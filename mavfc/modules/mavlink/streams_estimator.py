"""The estimator's own reports: ESTIMATOR_STATUS (QGroundControl's estimator flags),
GPS_GLOBAL_ORIGIN (the local frame's origin) and WIND_COV (the wind from the rotors' drag)."""

from __future__ import annotations

import math
from typing import Any

from mavfc.modules.mavlink.streams_base import INT32_MAX, NAN, Encoder, M, clamp_int, fresh

_WIND_MAX_AGE_US = 3_000_000  # the wind estimator publishes at 10 Hz in flight, 1 Hz on the ground


class EstimatorStatus(Encoder):
    """ESTIMATOR_STATUS (230), which QGroundControl turns into its estimator flags (attitude,
    velocity, relative / absolute horizontal position, absolute vertical). The flags come from the
    estimate's own validity and the accuracies from its ``eph_m`` / ``epv_m``; the innovation test
    ratios are not on the bus, so they go out as NaN ("unknown") rather than as a made-up 0 that
    would read as perfect."""

    MSG_ID = M.MAVLINK_MSG_ID_ESTIMATOR_STATUS
    TOPICS = ("vehicle_local_position", "vehicle_attitude")

    def build(self) -> Any:
        att = self.ctx.latest("vehicle_attitude")
        if att is None:
            return None
        flags = M.ESTIMATOR_ATTITUDE
        lp = self.ctx.latest("vehicle_local_position")
        t = att.timestamp_sample_us
        eph = epv = NAN
        if lp is not None:
            eph, epv = lp.eph_m, lp.epv_m
            t = lp.timestamp_sample_us
            if lp.xy_valid:
                flags |= (M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_POS_HORIZ_REL
                          | M.ESTIMATOR_PRED_POS_HORIZ_REL)
                if math.isfinite(lp.ref_lat_deg) and math.isfinite(lp.ref_lon_deg):
                    flags |= M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_ABS
            if lp.z_valid:
                flags |= M.ESTIMATOR_VELOCITY_VERT
                if math.isfinite(lp.ref_alt_amsl_m):
                    flags |= M.ESTIMATOR_POS_VERT_ABS
        return M.MAVLink_estimator_status_message(t, flags, NAN, NAN, NAN, NAN, NAN, NAN, eph, epv)


class GpsGlobalOrigin(Encoder):
    """GPS_GLOBAL_ORIGIN (49): the local frame's origin (the first good GPS fix, or what
    SET_GPS_GLOBAL_ORIGIN set), sent at once when it appears or changes; MAVSDK's
    ``telemetry.get_gps_global_origin`` asks for it with REQUEST_MESSAGE."""

    MSG_ID = M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
    TOPICS = ("vehicle_local_position",)

    def _origin(self) -> tuple[float, float, float] | None:
        lp = self.ctx.latest("vehicle_local_position")
        if lp is None or not (math.isfinite(lp.ref_lat_deg) and math.isfinite(lp.ref_lon_deg)
                              and math.isfinite(lp.ref_alt_amsl_m)):
            return None
        return lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m

    def build(self) -> Any:
        o = self._origin()
        if o is None:
            return None
        return M.MAVLink_gps_global_origin_message(clamp_int(o[0] * 1e7, -900_000_000, 900_000_000),
                                                   clamp_int(o[1] * 1e7, -1_800_000_000, 1_800_000_000),
                                                   clamp_int(o[2] * 1000.0, -INT32_MAX, INT32_MAX),
                                                   self.ctx.clock.now_us())

    def change_key(self) -> Any:
        return self._origin()


class WindCov(Encoder):
    """WIND_COV (231), from vehicle_wind (QGroundControl's wind values, MAVSDK's ``telemetry.wind``):
    wind_x/y north/east (the air's velocity), wind_z 0 (no vertical wind is estimated, as PX4);
    horiz_accuracy the filter's 1-sigma, sqrt(var_n + var_e); var_horiz the message's own meaning, the
    RMS of the 1 Hz low-passed wind about the estimate (PX4 puts the variance sum there); wind_alt the
    vehicle's AMSL altitude, NaN without an absolute height. Nothing before the first estimate, nor once
    drag fusion is switched off."""

    MSG_ID = M.MAVLINK_MSG_ID_WIND_COV
    TOPICS = ("vehicle_wind", "vehicle_local_position")

    def build(self) -> Any:
        w = self.ctx.latest("vehicle_wind")
        if not fresh(w, self.ctx.clock.now_us(), _WIND_MAX_AGE_US):  # none yet, or drag fusion switched off
            return None
        lp = self.ctx.latest("vehicle_local_position")
        alt = NAN
        if lp is not None and lp.z_valid and math.isfinite(lp.ref_alt_amsl_m):
            alt = lp.ref_alt_amsl_m - lp.position_ned_m[2]
        (wn, we), (pn, pe) = w.wind_ne_m_s, w.variance_ne_m2_s2
        return M.MAVLink_wind_cov_message(w.timestamp_sample_us, wn, we, 0.0, w.variability_m_s, 0.0, alt,
                                          math.sqrt(pn + pe), 0.0)
