"""Scalar low-pass filters: first-order IIR and second-order Butterworth biquad.

Why these two: the first-order filter is the cheapest smoother (one multiply-add) and is what a
PID uses on its D term; the biquad is PX4's ``LowPassFilter2p``, the standard gyro / D-term filter,
which rolls off at -40 dB/decade with less phase lag in the pass band than two cascaded
first-order stages.

Conventions shared by both classes:

* ``cutoff_hz <= 0`` (or non-finite) means *pass-through*: ``update(x)`` returns ``x``. That lets a
  parameter value of 0 disable a filter without the caller special-casing it.
* A non-finite input is ignored and the previous output is returned. One NaN from a glitching
  sensor would otherwise poison the filter state forever.
* ``reset(x)`` puts the filter in steady state at ``x`` (output = x, no transient).
* ``set_cutoff`` keeps the current output (re-seeds the state) so a live parameter change does
  not kick the loop.

Cost (timeit best-of-5, CPython 3.11, the dev VM): ``LowPass1.update`` ~0.07 us, ``LowPass2.update``
~0.14 us.
"""

from __future__ import annotations

import math

__all__ = ["LowPass1", "LowPass2", "alpha_for"]

_TWO_PI = 2.0 * math.pi
_isfinite = math.isfinite
_exp = math.exp


def alpha_for(cutoff_hz: float, dt: float) -> float:
    """Smoothing factor of a first-order low-pass for one step of ``dt`` seconds.

    Use as ``y += alpha_for(fc, dt) * (x - y)`` when the sample interval varies (the loop computes
    ``dt`` from sample timestamps). Exact zero-order-hold discretisation, ``1 - exp(-2 pi fc dt)``,
    rather than the backward-Euler ``dt / (dt + tau)``: it matches the continuous filter at any dt,
    so the step response does not depend on the loop rate.

    Returns 1.0 (pass-through) when ``cutoff_hz <= 0`` or is non-finite, and 0.0 (hold: no time
    has passed) when ``dt <= 0`` or is non-finite.
    """
    if not 0.0 < cutoff_hz < math.inf:
        return 1.0
    if not 0.0 < dt < math.inf:
        return 0.0
    return 1.0 - _exp(-_TWO_PI * cutoff_hz * dt)


class LowPass1:
    """First-order IIR low-pass ``y[k] = y[k-1] + alpha (x[k] - y[k-1])`` at a fixed sample rate.

    The state starts at 0.0 (call :meth:`reset` with the first sample to start without a ramp).
    """

    __slots__ = ("_alpha", "_y", "_cutoff_hz", "_sample_hz")

    def __init__(self, cutoff_hz: float, sample_hz: float) -> None:
        self._y = 0.0
        self._alpha = 1.0
        self._cutoff_hz = 0.0
        self._sample_hz = 0.0
        self.set_cutoff(cutoff_hz, sample_hz)

    def set_cutoff(self, cutoff_hz: float, sample_hz: float) -> None:
        """Change the cutoff; the current output is kept, so there is no step."""
        self._cutoff_hz = float(cutoff_hz)
        self._sample_hz = float(sample_hz)
        if 0.0 < sample_hz < math.inf:
            self._alpha = alpha_for(cutoff_hz, 1.0 / sample_hz)
        else:
            self._alpha = 1.0  # no usable sample rate: behave as a wire rather than freeze

    @property
    def cutoff_hz(self) -> float:
        return self._cutoff_hz

    @property
    def alpha(self) -> float:
        return self._alpha

    @property
    def output(self) -> float:
        return self._y

    def reset(self, x: float = 0.0) -> None:
        self._y = float(x) if _isfinite(x) else 0.0

    def update(self, x: float) -> float:
        if not _isfinite(x):
            return self._y
        y = self._y + self._alpha * (x - self._y)
        self._y = y
        return y


class LowPass2:
    """Second-order Butterworth low-pass (biquad, direct form II), as PX4's ``LowPassFilter2p``.

    Designed by the bilinear transform with frequency pre-warping, so the -3 dB point is exactly
    ``cutoff_hz``. ``cutoff_hz >= sample_hz / 2`` cannot be realised (``tan`` diverges at Nyquist)
    and is treated as pass-through, as PX4 does.

    Why direct form II: two state variables, and reset to a steady state is one division.
    """

    __slots__ = ("_b0", "_b1", "_b2", "_a1", "_a2", "_d1", "_d2", "_y", "_active",
                 "_cutoff_hz", "_sample_hz")

    def __init__(self, cutoff_hz: float, sample_hz: float) -> None:
        self._b0 = 1.0
        self._b1 = 0.0
        self._b2 = 0.0
        self._a1 = 0.0
        self._a2 = 0.0
        self._d1 = 0.0
        self._d2 = 0.0
        self._y = 0.0
        self._active = False
        self._cutoff_hz = 0.0
        self._sample_hz = 0.0
        self.set_cutoff(cutoff_hz, sample_hz)

    def set_cutoff(self, cutoff_hz: float, sample_hz: float) -> None:
        """Redesign the filter; the current output is kept (state re-seeded), so there is no step."""
        self._cutoff_hz = float(cutoff_hz)
        self._sample_hz = float(sample_hz)
        if not (0.0 < sample_hz < math.inf and 0.0 < cutoff_hz < 0.5 * sample_hz):
            self._active = False
            self._b0, self._b1, self._b2, self._a1, self._a2 = 1.0, 0.0, 0.0, 0.0, 0.0
            return
        ohm = math.tan(math.pi * cutoff_hz / sample_hz)
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        b0 = ohm * ohm / c
        self._b0 = b0
        self._b1 = 2.0 * b0
        self._b2 = b0
        self._a1 = 2.0 * (ohm * ohm - 1.0) / c
        self._a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
        self._active = True
        self.reset(self._y)

    @property
    def cutoff_hz(self) -> float:
        return self._cutoff_hz

    @property
    def output(self) -> float:
        return self._y

    def reset(self, x: float = 0.0) -> None:
        """Steady state at ``x``: the DC gain is 1, so the delay elements hold x / (b0 + b1 + b2)."""
        x = float(x) if _isfinite(x) else 0.0
        self._y = x
        if self._active:
            d = x / (self._b0 + self._b1 + self._b2)
            self._d1 = d
            self._d2 = d
        else:
            self._d1 = self._d2 = 0.0

    def update(self, x: float) -> float:
        if not _isfinite(x):
            return self._y
        if not self._active:
            self._y = x
            return x
        d1 = self._d1
        d2 = self._d2
        d0 = x - d1 * self._a1 - d2 * self._a2
        y = d0 * self._b0 + d1 * self._b1 + d2 * self._b2
        self._d2 = d1
        self._d1 = d0
        self._y = y
        return y
