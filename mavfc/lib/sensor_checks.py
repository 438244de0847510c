"""Sensor failure detection: is a sensor's data still worth using? Pure logic, no bus, no clock.

PX4 decides this in its sensor voter (``DataValidator``: no data, a timeout, stale identical
samples, a high error density) and in EKF2 (the magnetometer's field-strength check,
``EKF2_MAG_CHECK`` / ``EKF2_MAG_CHK_STR``). We have one instance of each sensor, so there is no
vote: a sensor that fails is *declared* failed, and the estimator and the commander act on that.
The fault names are PX4's voter flags, so the STATUSTEXT reads as PX4's ("Gyro #0 fail: STALE!"):

* ``TIMEOUT``: no new sample (a new ``timestamp_sample_us``) for ``timeout_us``: a stalled chip or
  driver, or an unplugged cable;
* ``STALE``: ``stale_samples`` new samples in a row with exactly identical values, after the data
  has been seen changing: a chip that froze (real sensors always carry noise, so identical floats
  mean nobody is measuring). Data that never changed since boot is a noise-free simulated sensor
  (the SIL's "truth" feedback), not a failure; a chip frozen from power-up is the driver's to
  report (``sensor_health``);
* ``ERR DNST``: implausible samples (NaN or infinite, an axis beyond the chip's range, a norm or a
  jump no vehicle produces) arriving densely: ``err_samples`` more bad than good, as PX4's error
  density (one glitch is not a failure; a corrupted bus is);
* ``INCONSISTENT`` (magnetometer only): the field strength is away from the one measured at boot
  by more than ``EKF2_MAG_CHK_STR`` (or outside the Earth's range, 0.45 +- 0.40 gauss, which is
  EKF2's gate when it has no world magnetic model), for ``err_samples`` samples in a row:
  magnetic interference, so the heading it gives is wrong.

A declared fault clears only after ``recover_us`` of good data (hysteresis: a flapping sensor is
reported once, not at every sample). A sensor never seen is not *present*; it is not declared
failed here (the HAL's device health reports a missing chip), and nothing uses it.

The caller decimates: it feeds the latest sample at its own rate (the monitor runs at 50 Hz, not
at the IMU rate), so the sample counts above are in the caller's samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TIMEOUT = "TIMEOUT"
STALE = "STALE"
ERR_DENSITY = "ERR DNST"
INCONSISTENT = "INCONSISTENT"

_INF = math.inf

EARTH_FIELD_GAUSS = 0.45  # EKF2's average Earth field strength, used without a world magnetic model
EARTH_FIELD_GATE_GAUSS = 0.40

# PX4's word for each sensor in its messages (STATUSTEXT and pre-arm texts).
LABELS = {"gyro": "Gyro", "accel": "Accel", "mag": "Compass", "baro": "Baro"}


@dataclass(frozen=True)
class CheckConfig:
    timeout_us: int
    stale_samples: int = 10
    err_samples: int = 5
    max_abs: float = math.inf  # per value (an axis): beyond it the chip is saturated or the data garbage
    norm_max: float = math.inf  # of the vector
    jump_max: float = math.inf  # largest plausible change of any value between two samples
    recover_us: int = 1_000_000


# Chip limits: the MPU-6050 at its widest ranges (2000 deg/s, 16 g; a reading at the limit is clipped,
# and only clipping sustained for err_samples is declared); a magnetometer reads a few gauss
# (the QMC5883L saturates at 8); the baro's altitude from pressure, between a mine and a jet, and a
# jump of 20 m in one 50 Hz sample (1000 m/s) is no flight.
GYRO = CheckConfig(timeout_us=200_000, max_abs=math.radians(2000.0) * 0.99)
# The accelerometer's norm needs no bound of its own: beyond 16 g * sqrt(3) some axis is beyond 16 g
# (and a norm near 0 is free fall, a true reading).
ACCEL = CheckConfig(timeout_us=200_000, max_abs=16 * 9.80665 * 0.99)
MAG = CheckConfig(timeout_us=1_000_000, max_abs=8.0)
BARO = CheckConfig(timeout_us=1_000_000, max_abs=12_000.0, jump_max=20.0)


class SensorCheck:
    """One sensor's verdict, fed the sensor's new samples (``values``: the vector, or a 1-tuple)."""

    def __init__(self, cfg: CheckConfig) -> None:
        self.cfg = cfg
        self.present = False
        self.fault = ""  # the declared fault ("" = healthy)
        self.detail = ""  # what was seen, for the message ("gyro 912.0 rad/s")
        self._last_t = -1
        self._last: tuple[float, ...] | None = None
        self._equal = 0
        self._varied = False  # has the data ever changed? (a perfect simulated sensor never does)
        self._density = 0
        self._raw = ""  # the fault seen in the latest data, before hysteresis
        self._raw_detail = ""
        self._good_since = -1

    def sample(self, t_sample_us: int, values: tuple[float, ...]) -> None:
        """A sample; one with the previous sample's time is not new (the driver re-published it)."""
        if t_sample_us == self._last_t:
            return
        self.present = True
        self._last_t = t_sample_us
        cfg = self.cfg
        mx = cfg.max_abs
        if mx < _INF and cfg.norm_max == _INF:
            # implausible()'s usual answer without the call, in one comparison per value: within a
            # finite range is finite too, and with no norm bound nothing else is checked
            for v in values:
                if not -mx <= v <= mx:
                    bad = self.implausible(values)
                    break
            else:
                bad = ""
        else:
            bad = self.implausible(values)
        last = self._last
        if not bad and last is not None and cfg.jump_max < _INF:
            if len(values) == 1 and len(last) == 1:  # the baro's altitude: the max below, of one value
                if math.isfinite(last[0]):
                    jump = abs(values[0] - last[0])
                    if jump > cfg.jump_max:
                        bad = f"jump {jump:.1f}"
            elif all(map(math.isfinite, last)):
                jump = max(abs(a - b) for a, b in zip(values, last))
                if jump > cfg.jump_max:
                    bad = f"jump {jump:.1f}"
        if values == last:
            self._equal += 1
        elif last is not None:
            self._equal, self._varied = 0, True
        self._last = values
        if bad:  # min(density + 1, 2 err_samples) / max(density - 1, 0), spelt out (no builtin calls)
            d, top = self._density + 1, 2 * cfg.err_samples
            self._density = d if d <= top else top
        else:
            d = self._density - 1
            self._density = d if d >= 0 else 0
        if self._density >= cfg.err_samples:
            self._raw, self._raw_detail = ERR_DENSITY, bad or self._raw_detail
        elif self._equal >= cfg.stale_samples and self._varied:
            self._raw, self._raw_detail = STALE, f"{self._equal + 1} identical samples"
        else:
            self._raw, self._raw_detail = "", ""

    def implausible(self, values: tuple[float, ...]) -> str:
        """Why one sample cannot be true ("" when it can)."""
        cfg = self.cfg
        for v in values:
            if not math.isfinite(v):
                return "not finite"
            if abs(v) > cfg.max_abs:
                return f"{v:.1f} out of range"
        if cfg.norm_max < math.inf:
            norm = math.sqrt(sum(v * v for v in values))
            if norm > cfg.norm_max:
                return f"norm {norm:.1f}"
        return ""

    def set_raw(self, fault: str, detail: str) -> None:
        """A fault found by a check outside this class (the magnetometer's strength), if none is already."""
        if fault and not self._raw:
            self._raw, self._raw_detail = fault, detail

    def evaluate(self, now_us: int) -> bool:
        """Update the declared fault at ``now_us``; True when it changed (the caller says so once)."""
        if not self.present:
            return False
        raw, detail = self._raw, self._raw_detail
        if now_us - self._last_t > self.cfg.timeout_us:
            raw, detail = TIMEOUT, f"no data for {(now_us - self._last_t) * 1e-6:.1f} s"
        before = self.fault
        if raw:
            self._good_since = -1
            if not self.fault:
                self.fault, self.detail = raw, detail
        elif self.fault:
            if self._good_since < 0:
                self._good_since = now_us
            if now_us - self._good_since >= self.cfg.recover_us:
                self.fault, self.detail = "", ""
        return self.fault != before

    @property
    def last_sample_us(self) -> int:
        return self._last_t

    @property
    def healthy(self) -> bool:
        return self.present and not self.fault


class MagStrengthCheck:
    """EKF2's magnetometer strength check: the field's norm against a reference, within a tolerance.

    The reference is the mean norm of the first ``ref_samples`` samples that lie in the Earth's
    range (learned on the ground at boot, as no world magnetic model is on board); the Earth's
    range itself always applies."""

    def __init__(self, tolerance_gauss: float, ref_samples: int = 25, fail_samples: int = 5) -> None:
        self.tolerance = tolerance_gauss
        self.ref_samples = ref_samples
        self.fail_samples = fail_samples
        self.reference = math.nan
        self._sum = 0.0
        self._n = 0
        self._bad = 0

    def check(self, field: tuple[float, float, float]) -> str:
        """"" or why the field is inconsistent (once ``fail_samples`` in a row are)."""
        norm = math.sqrt(field[0] ** 2 + field[1] ** 2 + field[2] ** 2)
        if not math.isfinite(norm):
            return ""  # the sample check reports it
        earth_ok = abs(norm - EARTH_FIELD_GAUSS) <= EARTH_FIELD_GATE_GAUSS
        if math.isnan(self.reference):
            if earth_ok:
                self._sum += norm
                self._n += 1
                if self._n >= self.ref_samples:
                    self.reference = self._sum / self._n
            ref_ok = True
        else:
            ref_ok = abs(norm - self.reference) <= self.tolerance
        self._bad = 0 if earth_ok and ref_ok else self._bad + 1
        if self._bad < self.fail_samples:
            return ""
        expected = self.reference if math.isfinite(self.reference) else EARTH_FIELD_GAUSS
        return f"{norm:.2f} G vs {expected:.2f}"  # short: the whole text fits one STATUSTEXT


def fail_text(name: str, fault: str) -> str:
    """PX4's voter message for a failed sensor ("Gyro #0 fail: TIMEOUT!")."""
    return f"{LABELS[name]} #0 fail: {fault}!"


def preflight_text(name: str, fault: str, detail: str) -> str:
    """PX4's pre-arm wording for a sensor the monitor declared failed."""
    if fault == INCONSISTENT:
        return "Preflight Fail: Strong magnetic interference" + (f" ({detail})" if detail else "")
    return f"Preflight Fail: no valid data from {LABELS[name]} 0 ({fault})"
