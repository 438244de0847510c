"""Injected time. Control code never reads the wall clock: it gets ``now_us()`` from one of these.

``LockstepClock`` is advanced by the simulator, so a SIL run is deterministic and runs as fast as
the CPU allows; ``MonotonicClock`` is for hardware. ``WallClock`` exists only for timeouts that
concern outside peers (link loss seen by a real ground station), which must stay on real time
whatever the simulation speed.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now_us(self) -> int: ...


class LockstepClock:
    __slots__ = ("_t_us",)

    def __init__(self, start_us: int = 0) -> None:
        self._t_us = int(start_us)

    def now_us(self) -> int:
        return self._t_us

    def set_us(self, t_us: int) -> None:
        if t_us < self._t_us:
            raise ValueError("lockstep time cannot go backwards")
        self._t_us = int(t_us)

    def advance_us(self, dt_us: int) -> None:
        self._t_us += int(dt_us)


class MonotonicClock:
    __slots__ = ("_t0",)

    def __init__(self) -> None:
        self._t0 = time.monotonic_ns()

    def now_us(self) -> int:
        return (time.monotonic_ns() - self._t0) // 1000


WallClock = MonotonicClock
