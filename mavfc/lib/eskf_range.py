"""Downward rangefinder aid of the error-state Kalman filter: height above a flat ground.

A base class of :class:`mavfc.lib.eskf.Eskf` (the chain ``EskfState -> EskfRange -> EskfAids ->
Eskf``; Eskf has the covariance, the scalar update and the delayed-state history), kept in its own
file so the other aids stay readable.

**Model (flat terrain).** The ground is a horizontal plane at NED height ``z_g`` (the *datum*,
down-positive, in the filter's local frame). A downward sensor on the body z axis reads the slant
distance ``d``; the height of the sensor above the ground is ``h = d cos(tilt)``, with
``cos(tilt) = R[2][2]`` from the filter's own attitude (an attitude error enters only to second
order). The measurement is the vertical position ``p_d = z_g - h``, taken ``rng_delay_s`` before
it arrived, so its row is the delayed-position one, ``dp_d - T dv_d``, as for the baro. While the
range is fused, the height follows it and the baro offset state is estimated against it (what
PX4's range height fusion does with ``EKF2_HGT_REF`` = range).

**The datum.** On the ground (the caller says so: disarmed) nothing is fused; the datum is learnt
as the running mean of ``p_d + h`` over the last ``_DATUM_N`` readings, so a constant offset of
the sensor (and the lens height above the vehicle's reference point) cancels. On the ground a
sensor inside its blind zone reports nothing valid; the caller then passes ``EKF2_MIN_RNG``, the
expected reading on the ground (PX4's meaning). A filter that starts in the air takes its datum
from the first reading (height continuity). After ``reset_timeout_s`` of rejected readings the
ground is taken to have stepped (a table, a roof): the datum moves by the innovation, the way the
baro is re-referenced.

**Left out**, against PX4: a terrain *state* estimated in the filter (PX4 fuses range into a
terrain height with its own process noise ``EKF2_TERR_NOISE`` and gradient ``EKF2_TERR_GRAD``, so
it can fly over sloping ground); the sensor's position on the body (``EKF2_RNG_POS_*``, a lever
arm); its pitch (``EKF2_RNG_PITCH``); the kinematic consistency (obstruction) check
(``EKF2_RNG_K_GATE``); the quality hysteresis (``EKF2_RNG_QLTY_T``); optical flow.
"""

from __future__ import annotations

import math

from mavfc.lib.eskf_state import EskfState

_isfinite = math.isfinite
_DATUM_N = 50  # readings in the ground datum's running mean (0.5 s at 100 Hz)
_RNG_AVG_US = 40_000  # readings averaged per update, as baro and mag are (see eskf_aids)


class EskfRange(EskfState):
    """The range update; every method needs the state of :class:`~mavfc.lib.eskf.Eskf`."""

    def _range_restart(self) -> None:
        self._rng_datum = math.nan  # ground height, local NED down (m)
        self._rng_datum_n = 0
        self._rng_acc: list = [0, 0.0, 0.0, 0, 0.0]  # [n, sum y, sum T, first time, sum r]
        self._rng_ok_us = -1
        self._rng_aid_us = -1
        self._rng_hagl = math.nan  # last measured height of the sensor above the ground (m)

    @property
    def range_datum_m(self) -> float:
        """Ground height in the local frame (NED down, m); NaN until learnt."""
        return self._rng_datum

    @property
    def dist_bottom_m(self) -> float:
        """Estimated height of the sensor above the ground (PX4's ``dist_bottom``); NaN without a datum."""
        return self._rng_datum - self._p[2]

    @property
    def dist_bottom_valid(self) -> bool:
        """A range reading was fused within ``noaid_timeout_s`` (PX4's ``dist_bottom_valid``)."""
        return self._rng_aid_us >= 0 and self._t_us - self._rng_aid_us <= self._noaid_us

    def fuse_range(self, t_us: int, distance_m: float, on_ground: bool = False, var_m2: float = math.nan) -> bool:
        """One downward range reading (slant distance along body z, m) sampled at ``t_us`` (before
        ``rng_delay_s``). ``on_ground``: the vehicle rests on the ground, so the reading teaches the
        datum instead of being fused. ``var_m2`` (if finite and larger) overrides the configured
        noise. True if the reading was used (fused, averaged for fusion, or learnt)."""
        if self._t_us < 0:
            return False
        if not (_isfinite(distance_m) and distance_m > 0.0):
            self.bad_inputs += 1
            return False
        cfg = self.cfg
        cos_tilt = self._R[8]
        if cos_tilt < cfg.rng_cos_max_tilt:  # too tilted: the beam may not hit the ground below
            self.rng_tilt_skips += 1
            return False
        h = distance_m * cos_tilt
        self._rng_hagl = h
        t_m = t_us - self._rng_delay_us
        pm, _ = self._state_at(t_m)
        if on_ground:
            n = min(self._rng_datum_n + 1, _DATUM_N)
            z = pm[2] + h
            self._rng_datum = z if self._rng_datum_n == 0 else self._rng_datum + (z - self._rng_datum) / n
            self._rng_datum_n = n
            self._rng_acc = [0, 0.0, 0.0, 0, 0.0]
            self._rng_ok_us = self._t_us
            return True
        self._rng_datum_n = 0  # the next time on the ground starts a fresh mean
        if not _isfinite(self._rng_datum):  # started in the air: keep the height, learn the ground
            self._rng_datum = pm[2] + h
            self._rng_ok_us = self._t_us
            return True
        r = cfg.rng_noise_m ** 2 + (cfg.rng_sfe * distance_m) ** 2
        if _isfinite(var_m2) and var_m2 > r:
            r = var_m2
        T = self._delay(t_m)
        acc = self._rng_acc
        if acc[0] == 0:
            acc[3] = t_us
        acc[0] += 1
        acc[1] += (self._rng_datum - h) - pm[2]
        acc[2] += T
        acc[4] += r
        if t_us - acc[3] < _RNG_AVG_US - 1:
            return True
        n = acc[0]
        y, T, r = acc[1] / n, acc[2] / n, acc[4] / n
        self._rng_acc = [0, 0.0, 0.0, 0, 0.0]
        now = self._t_us
        ph, s = self._innov(((2, 1.0), (5, -T)), r / n)
        if y * y <= cfg.rng_gate_sigma ** 2 * s:
            self._update(ph, s, y)
            self._rng_ok_us = self._rng_aid_us = self._v_aid_us = now
            return True
        self.rng_rejects += 1
        if now - self._rng_ok_us > self._reset_us:  # the ground stepped and stays there: move the datum
            self._rng_datum -= y
            self.rng_redatums += 1
            self._rng_ok_us = now
        return False
