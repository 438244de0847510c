"""Scalar PID with anti-windup, D on measurement and a filtered D term (PX4 ``lib/pid``, ``AC_PID``).

Design choices and why:

* **P on error, D on measurement.** A setpoint step then moves the output by ``kp * step`` only;
  differentiating the error would add a ``kd * step / dt`` spike (derivative kick) that saturates
  the motors for one sample.
* **D from a supplied rate when available.** Controllers usually have the derivative of their
  measurement already (gyro for an angle loop, velocity for a position loop, the velocity error
  when a velocity feed-forward is given). ``measurement_rate`` finite -> ``D = -kd * rate``;
  otherwise the measurement is differentiated between calls. The first call after construction or
  :meth:`Pid.reset` has no previous sample, so its differentiated D is 0 (no spike).
* **First-order low-pass on D** (``d_cutoff_hz``, 0 = off), discretised with the call's own dt
  (exact ``1 - exp(-2 pi fc dt)``), because D amplifies sensor noise most.
* **Anti-windup, three layers.** (1) ``saturation`` from downstream (the mixer's flags): +1 means
  the actuator cannot go further positive, so an integration step that would push the output more
  positive is dropped; -1 likewise for negative. (2) Conditional integration: the step is also
  dropped when the output is already clamped by ``output_limit`` in the same direction. (3) The
  integrator is clamped to ``+-integrator_limit``. The direction test uses the sign of the
  integration step ``ki * error * dt``, which equals the error's sign for the usual ``ki > 0``.
* **Never NaN out.** ``dt <= 0`` or non-finite returns the last output and leaves the state
  alone (a repeated or out-of-order sample). A non-finite setpoint or measurement does the same;
  the state is only committed when the new output is finite. A NaN ``feedforward`` means "unset"
  (the project's setpoint convention) and counts as 0.

Output: ``clamp(P + I + D + feedforward, +-output_limit)``, with I the integrator *after* this
step's update.

Cost: ``update`` ~0.45 us per call (timeit best-of-5, CPython 3.11 on the dev VM, D filter on and
D from the measurement derivative; ``tests/lib/test_lib_pid.py`` prints the figure with ``-s``).
"""

from __future__ import annotations

import math

__all__ = ["Pid"]

_INF = math.inf
_NAN = math.nan
_TWO_PI = 2.0 * math.pi
_isfinite = math.isfinite
_exp = math.exp


def _limit(value: float) -> float:
    """Limits are magnitudes; NaN means "unset" = no limit."""
    v = abs(float(value))
    return _INF if v != v else v


class Pid:
    """Single-axis PID controller; see the module docstring for the behaviour contract."""

    __slots__ = ("_kp", "_ki", "_kd", "_i_lim", "_out_lim", "_d_cutoff_hz", "_d_w",
                 "_integrator", "_prev_meas", "_has_prev", "_d_filt", "_last_output")

    def __init__(self, kp: float = 0.0, ki: float = 0.0, kd: float = 0.0,
                 integrator_limit: float = _INF, output_limit: float = _INF,
                 d_cutoff_hz: float = 0.0) -> None:
        self._kp = 0.0
        self._ki = 0.0
        self._kd = 0.0
        self._i_lim = _INF
        self._out_lim = _INF
        self._d_cutoff_hz = 0.0
        self._d_w = 0.0
        self._integrator = 0.0
        self._prev_meas = 0.0
        self._has_prev = False
        self._d_filt = 0.0
        self._last_output = 0.0
        self.set_gains(kp, ki, kd)
        self.set_limits(integrator_limit, output_limit)
        self.set_d_cutoff(d_cutoff_hz)

    # ------------------------------------------------------------------ setters

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        """New gains take effect on the next update. The integrator keeps its value (it holds the
        accumulated ``ki * e * dt``, not ``e``), so a gain change does not bump the output."""
        self._kp = float(kp)
        self._ki = float(ki)
        self._kd = float(kd)

    def set_limits(self, integrator_limit: float, output_limit: float) -> None:
        """Magnitudes (sign ignored; NaN = unlimited). The integrator is clamped at once."""
        self._i_lim = _limit(integrator_limit)
        self._out_lim = _limit(output_limit)
        i = self._integrator
        self._integrator = self._i_lim if i > self._i_lim else (-self._i_lim if i < -self._i_lim else i)

    def set_d_cutoff(self, hz: float) -> None:
        """D-term low-pass cutoff; 0 (or negative, or non-finite) disables the filter."""
        hz = float(hz)
        self._d_cutoff_hz = hz if 0.0 < hz < _INF else 0.0
        self._d_w = _TWO_PI * self._d_cutoff_hz

    # ------------------------------------------------------------------ state

    @property
    def integrator(self) -> float:
        return self._integrator

    @property
    def last_output(self) -> float:
        return self._last_output

    @property
    def gains(self) -> tuple[float, float, float]:
        return (self._kp, self._ki, self._kd)

    def reset(self, integrator: float = 0.0) -> None:
        """Clear the derivative history and set the integrator (bumpless hand-over: seed it with
        the output the previous controller was producing). ``last_output`` becomes the output this
        controller would give at zero error."""
        i = float(integrator) if _isfinite(integrator) else 0.0
        lim = self._i_lim
        i = lim if i > lim else (-lim if i < -lim else i)
        self._integrator = i
        self._has_prev = False
        self._d_filt = 0.0
        ol = self._out_lim
        self._last_output = ol if i > ol else (-ol if i < -ol else i)

    # ------------------------------------------------------------------ update

    def update(self, setpoint: float, measurement: float, dt: float, saturation: int = 0,
               measurement_rate: float = _NAN, feedforward: float = 0.0) -> float:
        if not 0.0 < dt < _INF:
            return self._last_output
        error = setpoint - measurement
        p = self._kp * error

        # D on measurement
        if _isfinite(measurement_rate):
            d_raw = -self._kd * measurement_rate
        elif self._has_prev:
            d_raw = -self._kd * (measurement - self._prev_meas) / dt
        else:
            d_raw = 0.0
        if not self._has_prev:
            d = d_raw  # seed the filter: no ramp from 0 and no spike
        elif self._d_w > 0.0:
            d = self._d_filt + (1.0 - _exp(-self._d_w * dt)) * (d_raw - self._d_filt)
        else:
            d = d_raw

        if feedforward != feedforward:
            feedforward = 0.0

        # I with anti-windup
        i_old = self._integrator
        di = self._ki * error * dt
        if (saturation > 0 and di > 0.0) or (saturation < 0 and di < 0.0):
            di = 0.0
        i_new = i_old + di
        lim = self._out_lim
        u = p + i_new + d + feedforward
        if (u > lim and di > 0.0) or (u < -lim and di < 0.0):
            i_new = i_old  # conditional integration: output already clamped this way
            u = p + i_new + d + feedforward
        ilim = self._i_lim
        if i_new > ilim:
            i_new = ilim
            u = p + i_new + d + feedforward
        elif i_new < -ilim:
            i_new = -ilim
            u = p + i_new + d + feedforward

        if not _isfinite(u):
            return self._last_output  # bad input: keep the state untouched

        self._integrator = i_new
        self._prev_meas = measurement
        self._has_prev = True
        self._d_filt = d
        if u > lim:
            u = lim
        elif u < -lim:
            u = -lim
        self._last_output = u
        return u
