"""The error-state Kalman filter's aiding sources: GPS (delayed position, velocity, altitude), baro,
magnetometer heading, external vision, zero-velocity and fake-position updates. A base class of
:class:`mavfc.lib.eskf.Eskf` (which owns the covariance and the scalar update) in the chain
``EskfState -> EskfRange -> EskfAids -> Eskf`` (:mod:`mavfc.lib.eskf_state` says why); split out to
keep each file readable. The measurement models are documented in :mod:`mavfc.lib.eskf`."""

from __future__ import annotations

import math

from mavfc.lib.eskf_math import DIAG, ROW_INDEX, Vec3, _euler, _rot, _wrap
from mavfc.lib.eskf_math import N_STATES as _N
from mavfc.lib.eskf_range import EskfRange

_isfinite = math.isfinite
_P_MIN = 1e-14
# Baro and magnetometer samples (50 Hz) are averaged over this long and fused once with the
# variance divided by their number, as EKF2 down-samples its aids to the filter rate: the same
# information for a fifth of the updates (each scalar update costs ~8 us; ~25 us before the packed P).
_AID_AVG_US = 80_000
_ORIGIN_VAR = 0.01 ** 2  # m^2: horizontal position variance at the first fix (the origin, up to its noise)


class EskfAids(EskfRange):
    """Measurement updates; every method needs the state of :class:`~mavfc.lib.eskf.Eskf`."""

    def fuse_gps(self, t_us: int, north_m: float, east_m: float, alt_amsl_m: float, vel_ned: Vec3) -> None:
        """One GPS fix stamped on arrival at ``t_us`` (measured ``gps_delay_s`` earlier), local NED."""
        if self._t_us < 0:
            return
        if not _isfinite(north_m + east_m + vel_ned[0] + vel_ned[1] + vel_ned[2]):
            self.bad_inputs += 1
            return
        cfg = self.cfg
        t_m = t_us - self._gps_delay_us
        T = self._delay(t_m)
        now = self._t_us
        rp, rv = cfg.gps_pos_noise_m ** 2, cfg.gps_vel_noise_m_s ** 2
        if not self._h_init:  # first fix: the horizontal position and velocity are the GPS's
            self._reset_horizontal(north_m + vel_ned[0] * T, east_m + vel_ned[1] * T, vel_ned[0], vel_ned[1])
            # The first fix is the origin of the local frame: there the position is known exactly (by
            # definition), so later fixes carry only the receiver's drift, not a re-averaged origin.
            self._reset_state_cov(0, _ORIGIN_VAR)
            self._reset_state_cov(1, _ORIGIN_VAR)
            self._h_init = True
            self._gps_pos_ok_us = self._h_aid_us = now
            return
        # horizontal position, as a pair
        pm, vm = self._state_at(t_m)
        yn, ye = north_m - pm[0], east_m - pm[1]
        hn, he = ((0, 1.0), (3, -T)), ((1, 1.0), (4, -T))
        phn, sn = self._innov(hn, rp)
        _, se = self._innov(he, rp)
        if yn * yn > self._gate2 * sn or ye * ye > self._gate2 * se:
            self.gps_pos_rejects += 1
            if now - self._gps_pos_ok_us > self._reset_us:
                self._reset_horizontal(north_m + vel_ned[0] * T, east_m + vel_ned[1] * T, vel_ned[0], vel_ned[1])
                self.xy_resets += 1
                self._gps_pos_ok_us = self._h_aid_us = now
                return
        else:
            self._update(phn, sn, yn)
            pm, vm = self._state_at(t_m)
            phe, se = self._innov(he, rp)
            self._update(phe, se, east_m - pm[1])
            self._gps_pos_ok_us = self._h_aid_us = now
        # velocity, horizontal as a pair, then vertical
        pm, vm = self._state_at(t_m)
        hvn, hve = self._vel_row(0, T), self._vel_row(1, T)
        yn, ye = vel_ned[0] - vm[0], vel_ned[1] - vm[1]
        phn, sn = self._innov(hvn, rv)
        _, se = self._innov(hve, rv)
        if yn * yn > self._gate2 * sn or ye * ye > self._gate2 * se:
            self.gps_vel_rejects += 1
        else:
            self._update(phn, sn, yn)
            pm, vm = self._state_at(t_m)
            phe, se = self._innov(hve, rv)
            self._update(phe, se, vel_ned[1] - vm[1])
        pm, vm = self._state_at(t_m)
        if not self._scalar(self._vel_row(2, T), cfg.gps_vz_noise_m_s ** 2, vel_ned[2] - vm[2]):
            self.gps_vel_rejects += 1
        if _isfinite(alt_amsl_m):
            self._fuse_gps_alt(alt_amsl_m, t_m, T)

    def _fuse_gps_alt(self, alt: float, t_m: int, T: float) -> None:
        if not self._v_init:  # no baro: GPS altitude is the datum
            self._ref_alt = alt
            self._v_init = True
            self._v_aid_us = self._t_us
            return
        if not _isfinite(self._ref_alt):  # baro first: the height keeps its origin, GPS is referred to it
            pm, _ = self._state_at(t_m)
            self._ref_alt = alt + pm[2]
            return
        pm, _ = self._state_at(t_m)
        y = -(alt - self._ref_alt) - pm[2]
        if self._scalar(((2, 1.0), (5, -T)), self.cfg.gps_alt_noise_m ** 2, y):
            self._v_aid_us = self._t_us
        else:
            self.gps_alt_rejects += 1

    def _reset_horizontal(self, n: float, e: float, vn: float, ve: float) -> None:
        dx = [0.0] * _N
        dx[0], dx[1] = n - self._p[0], e - self._p[1]
        self.xy_reset_counter += 1
        self.xy_reset_delta = (dx[0], dx[1])
        dx[3], dx[4] = vn - self._v[0], ve - self._v[1]
        self._inject(dx)
        cfg = self.cfg
        for i, var in ((0, cfg.gps_pos_noise_m ** 2), (1, cfg.gps_pos_noise_m ** 2),
                       (3, cfg.gps_vel_noise_m_s ** 2), (4, cfg.gps_vel_noise_m_s ** 2)):
            self._reset_state_cov(i, var)

    def _reset_state_cov(self, i: int, var: float) -> None:
        Pk = self._Pk
        for k in ROW_INDEX[i]:
            Pk[k] = 0.0
        Pk[DIAG[i]] = var

    def fuse_baro(self, t_us: int, alt_amsl_m: float) -> None:
        """One barometric altitude (AMSL from pressure), sampled at ``t_us``."""
        if self._t_us < 0:
            return
        if not _isfinite(alt_amsl_m):
            self.bad_inputs += 1
            return
        now = self._t_us
        r = self.cfg.baro_noise_m ** 2
        zb = -alt_amsl_m
        if not self._v_init:  # boot height is 0 by definition; the reading's noise belongs to c
            self._p[2] = 0.0
            self._v[2] = 0.0
            self._reset_state_cov(2, _P_MIN)
            self._reset_state_cov(5, 0.1 ** 2)
            self._c = zb
            self._reset_state_cov(15, r)
            self._v_init = self._baro_init = True
            self._baro_ok_us = self._v_aid_us = now
            return
        if not self._baro_init:
            pm, _ = self._state_at(t_us)
            self._c = zb - pm[2]
            self._reset_state_cov(15, r)
            self._baro_init = True
            self._baro_ok_us = now
            return
        T = self._delay(t_us)
        pm, _ = self._state_at(t_us)
        acc = self._baro_acc  # [n, sum y, sum T, first sample time]: averaged over _AID_AVG_US
        if acc[0] == 0:
            acc[3] = t_us
        acc[0] += 1
        acc[1] += zb - (pm[2] + self._c)
        acc[2] += T
        if t_us - acc[3] < _AID_AVG_US:
            return
        n = acc[0]
        y, T = acc[1] / n, acc[2] / n
        self._baro_acc = [0, 0.0, 0.0, 0]
        if self._scalar(((2, 1.0), (5, -T), (15, 1.0)), r / n, y):
            self._baro_ok_us = self._v_aid_us = now
            return
        self.baro_rejects += 1
        if now - self._baro_ok_us > self._reset_us:  # the baro stepped and stays there: re-reference
            self._c += y
            self._reset_state_cov(15, r)
            self.baro_rerefs += 1
            self._baro_ok_us = self._v_aid_us = now

    def fuse_mag_heading(self, mag_frd: Vec3, decl_rad: float = 0.0) -> None:
        """Heading from one magnetometer sample (any unit), tilt-compensated with the current
        attitude; ``decl_rad`` turns magnetic into true north."""
        mx, my, mz = mag_frd
        if self._t_us < 0 or not _isfinite(mx + my + mz):
            return
        # The tilt-compensated heading minus the filter's yaw, ``yaw_m - yaw`` (yaw_m: the field
        # levelled by the current roll and pitch, atan2(-h_y, h_x)), is simply minus the direction
        # of the field rotated into the world frame by the current attitude: the levelled field is
        # that world field turned by -yaw. So no Euler angles: one rotation and one atan2.
        R = self._R
        wx = R[0] * mx + R[1] * my + R[2] * mz
        wy = R[3] * mx + R[4] * my + R[5] * mz
        if wx == 0.0 and wy == 0.0:
            return
        y = _wrap(math.atan2(-wy, wx) + decl_rad)
        if not self._yaw_aligned:  # aligned before the first magnetometer sample: take its heading
            self._yaw_reset(y, self.cfg.heading_noise_rad ** 2)
            return
        acc = self._mag_acc  # [n, sum y, first call time]: averaged over _AID_AVG_US
        if acc[0] == 0:
            acc[2] = self._t_us
        acc[0] += 1
        acc[1] += y
        if self._t_us - acc[2] < _AID_AVG_US:
            return
        n = acc[0]
        self._mag_acc = [0, 0.0, 0]
        if not self._yaw_obs(acc[1] / n, self.cfg.heading_noise_rad ** 2 / n):
            self.heading_rejects += 1

    def _yaw_reset(self, dyaw: float, var: float) -> None:
        h = 0.5 * dyaw
        q0, q1, q2, q3 = self._q
        c, sn = math.cos(h), math.sin(h)
        self._q = (c * q0 - sn * q3, c * q1 - sn * q2, c * q2 + sn * q1, c * q3 + sn * q0)
        self._R = _rot(self._q)
        self._reset_state_cov(8, var)
        self._yaw_aligned = True

    def _yaw_obs(self, y: float, r: float) -> bool:
        """Yaw measurement: a rotation about world down changes the ZYX yaw one to one."""
        return self._scalar(((8, 1.0),), r, y)

    def fuse_vision(self, t_us: int, position_ned_m: Vec3, yaw_rad: float = math.nan, use_hpos: bool = True,
                    use_vpos: bool = True, use_yaw: bool = True, pos_var_m2: float = math.nan) -> None:
        """External vision / motion-capture position (local NED, sampled at ``t_us`` minus
        ``ev_delay_s``) and optionally yaw. ``pos_var_m2`` (if finite and larger) overrides the
        configured noise."""
        if self._t_us < 0:
            return
        x, y_, z = position_ned_m
        cfg = self.cfg
        r = cfg.ev_pos_noise_m ** 2
        if _isfinite(pos_var_m2) and pos_var_m2 > r:
            r = pos_var_m2
        t_m = t_us - self._ev_delay_us
        T = self._delay(t_m)
        now = self._t_us
        if use_hpos and _isfinite(x + y_):
            if not self._h_init:
                self._reset_horizontal(x, y_, 0.0, 0.0)
                self._h_init = True
                self._h_aid_us = now
            else:
                ok = True
                for i, zi in ((0, x), (1, y_)):
                    pm, _ = self._state_at(t_m)
                    ok = self._scalar(((i, 1.0), (3 + i, -T)), r, zi - pm[i]) and ok
                if ok:
                    self._h_aid_us = now
                else:
                    self.ev_rejects += 1
        if use_vpos and _isfinite(z):
            pm, _ = self._state_at(t_m)
            if not self._v_init:
                self._p[2] = z
                self._reset_state_cov(2, r)
                self._v_init = True
                self._v_aid_us = now
            elif self._scalar(((2, 1.0), (5, -T)), r, z - pm[2]):
                self._v_aid_us = now
            else:
                self.ev_rejects += 1
        if use_yaw and _isfinite(yaw_rad):
            if not self._yaw_aligned:
                self._yaw_reset(_wrap(yaw_rad - _euler(self._q)[2]), cfg.ev_yaw_noise_rad ** 2)
            elif not self._yaw_obs(_wrap(yaw_rad - _euler(self._q)[2]), cfg.ev_yaw_noise_rad ** 2):
                self.ev_rejects += 1

    def fuse_vision_velocity(self, t_us: int, vel_ned_m_s: Vec3, var_m2_s2: float = math.nan) -> bool:
        """External vision / VIO velocity in local NED (sampled at ``t_us`` minus ``ev_delay_s``):
        three delayed scalar updates, as the GPS velocity's. An accepted horizontal velocity is
        horizontal aiding (PX4's "EV velocity" aid): the position dead-reckons on it, stays valid, and
        no fake position is fused. ``var_m2_s2`` (if finite and larger) overrides
        ``ev_vel_noise_m_s``. Returns whether the horizontal pair was accepted."""
        if self._t_us < 0:
            return False
        vx, vy, vz = vel_ned_m_s
        r = self.cfg.ev_vel_noise_m_s ** 2
        if _isfinite(var_m2_s2) and var_m2_s2 > r:
            r = var_m2_s2
        t_m = t_us - self._ev_delay_us
        T = self._delay(t_m)
        _, vm = self._state_at(t_m)
        ok = False
        if _isfinite(vx + vy):
            ok = self._scalar(self._vel_row(0, T), r, vx - vm[0])
            ok = self._scalar(self._vel_row(1, T), r, vy - vm[1]) and ok
            if ok:
                self._h_aid_us = self._t_us
                self._h_init = True  # dead reckoning from where the estimate is (no absolute position)
            else:
                self.ev_rejects += 1
        if _isfinite(vz) and not self._scalar(self._vel_row(2, T), r, vz - vm[2]):
            self.ev_rejects += 1
        return ok

    def vision_reset(self, position_ned_m: Vec3, use_hpos: bool, use_vpos: bool) -> None:
        """The vision system restarted its frame (ODOMETRY ``reset_counter`` changed): jump the
        position to the new frame's, as EKF2 resets to vision, instead of gating the step out. The
        jump is reported (``xy/z_reset_counter`` and delta) so held setpoints move with it."""
        x, y, z = position_ned_m
        if self._t_us < 0:
            return
        if use_hpos and _isfinite(x + y):
            self._reset_horizontal(x, y, self._v[0], self._v[1])
            self._h_aid_us = self._t_us
            self._h_init = True
        if use_vpos and _isfinite(z):
            self.z_reset_delta = z - self._p[2]
            self.z_reset_counter += 1
            self._p[2] = z
            self._reset_state_cov(2, self.cfg.ev_pos_noise_m ** 2)
            self._v_aid_us = self._t_us
            self._v_init = True

    def fuse_zero_velocity(self, noise_m_s: float = 0.05) -> bool:
        """The vehicle is known to be at rest (disarmed on the ground): velocity 0 (PX4's zero
        velocity update). It pins the height and the tilt while the baro offset and the biases
        settle. Gated like any aid: a vehicle carried by hand is not pinned."""
        if self._t_us < 0:
            return False
        r = noise_m_s * noise_m_s
        ok = True
        for i in (3, 4, 5):
            ok = self._scalar(((i, 1.0),), r, -self._v[i - 3]) and ok
        return ok

    def _fuse_fake_position(self) -> None:
        """No horizontal aid: hold the last position (keeps velocity and tilt bounded)."""
        if self._fake_pos is None:
            self._fake_pos = (self._p[0], self._p[1])
        r = self.cfg.fake_pos_noise_m ** 2
        for i in (0, 1):
            ph, s = self._innov(((i, 1.0),), r)
            self._update(ph, s, self._fake_pos[i] - self._p[i])
