"""Pacing and a guaranteed safe exit for a :class:`~mavfc.app.vehicle.VehicleApp`.

Two pacings, one app:

* :func:`run_realtime` (hardware): the app's clock is a :class:`~mavfc.clock.MonotonicClock`; the
  runner sleeps until the next module is due, then ticks. A tick that starts more than one
  inner-loop period late is counted (``Autopilot.late``, shown by ``loop_stats()``).
* :func:`run_lockstep` (the simulator, the chip emulators): each period the plant is advanced to
  the new time (``step_to``), the :class:`~mavfc.clock.LockstepClock` set, the app ticked, and
  the wall clock paced to ``speed`` (``math.inf``: as fast as the CPU allows).

:func:`run_app` wraps either: SIGINT/SIGTERM end the loop at the next tick, and whatever ends it
(a signal, ``duration``, an unhandled error) ``app.shutdown()`` runs: motors to the disarmed
pulse first. Sleeping lives here, never in a module.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from mavfc.clock import LockstepClock

from .vehicle import VehicleApp

StopFn = Callable[[], bool]


@contextmanager
def stop_on_signals() -> Iterator[Callable[[], bool]]:
    """SIGINT and SIGTERM set a flag the loop polls (handlers only in the main thread; the previous
    handlers come back on exit).

    The flag is a plain list item, not a ``threading.Event``: a handler runs in the main thread
    between any two bytecodes, so a second signal can run it again *inside* the first one. An
    ``Event.set`` there waits for the lock that the interrupted ``Event.set`` holds, in the same
    thread: the autopilot hung for good (seen with ``timeout`` and a ``kill`` both sending SIGTERM
    to ``mavfc sil``). Storing ``True`` takes no lock."""
    stopped = [False]

    def handler(signum: int, frame: Any) -> None:
        stopped[0] = True

    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    try:
        yield lambda: stopped[0]
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def run_realtime(app: VehicleApp, should_stop: StopFn, duration_s: float | None = None) -> None:
    """Hardware pacing on the app's (monotonic) clock."""
    clock = app.clock
    t_end = None if duration_s is None else clock.now_us() + int(duration_s * 1e6)
    while not should_stop():
        now = clock.now_us()
        if t_end is not None and now >= t_end:
            break
        due = app.ap.next_due_us()
        if due > now:
            time.sleep(min(due - now, 10_000) / 1e6)
            continue
        ap = app.ap  # a new Autopilot after a reboot
        if now - due > app.period_us:
            ap.late += 1
        app.step()


def run_lockstep(app: VehicleApp, clock: LockstepClock, step_to: Callable[[int], None], *, speed: float = 1.0,
                 duration_s: float | None = None, should_stop: StopFn = lambda: False,
                 after_step: Callable[[], None] | None = None) -> None:
    """Advance the plant and the app together, one inner-loop period at a time."""
    t0_wall = time.monotonic()
    t0 = clock.now_us()
    while not should_stop():
        t = clock.now_us() + app.period_us
        step_to(t)
        clock.set_us(t)
        app.step()
        if after_step is not None:
            after_step()
        elapsed_s = (t - t0) / 1e6
        if duration_s is not None and elapsed_s >= duration_s:
            break
        if speed != math.inf:
            ahead = t0_wall + elapsed_s / speed - time.monotonic()
            if ahead > 0.002:
                time.sleep(ahead)
            elif -ahead > app.period_us / 1e6 / speed:
                app.ap.late += 1


def run_app(app: VehicleApp, loop: Callable[[StopFn], None], should_stop: StopFn | None = None) -> None:
    """Run ``loop(should_stop)`` until a signal, ``should_stop()`` or the loop itself ends it, then
    shut the app down whatever happened (an exception still propagates, after the safe state)."""
    try:
        with stop_on_signals() as signalled:
            stop = signalled if should_stop is None else (lambda: signalled() or should_stop())
            loop(stop)
    finally:
        app.shutdown()
