"""The commander's sensor failsafes: what the vehicle does when the sensor monitor declares a gyro,
accelerometer, magnetometer or barometer failed (``sensors_status``), and the pre-arm verdict.

PX4 is the reference. Its failsafe state machine has no "sensor failed" trigger of its own: a
failed sensor makes the estimate it feeds invalid, and a mode that needs that estimate cannot run.
Without attitude no mode can run, not even Descend, so PX4 ends in *Terminate*. We mirror that:

* **gyro** failed in flight: the attitude is invalid (it is the gyro integrated): flight
  termination (the motors stop, the vehicle is disarmed), PX4's Terminate, which cannot be taken
  over. ``CBRK_FLIGHTTERM`` = 121212 disables termination (PX4's circuit breaker): the vehicle
  then tries to Land on what is left. PX4's default is 121212, but PX4's breaker only gates the
  failure detector: an invalid attitude terminates there whatever it says. Our default is 0 so
  the default action is PX4's; in SIL, landing on a stuck gyro tumbles to the ground within a
  second and stays armed (the land detector cannot see a landing on a garbage attitude).
* **accelerometer** failed in flight (gyro fine): the attitude is still valid (the estimator
  replaces the accelerometer, :mod:`mavfc.modules.ekf`), the velocity rests on GPS and baro only:
  **Land**. The pilot may take over by selecting a mode (PX4 allows takeover of Land).
* either on the ground while armed: **disarm** (nothing can take off on it).
* **baro** failed: the estimator uses GPS height (EKF2's fallback); a warning. If the height is lost
  too, the estimate failsafes act. **magnetometer** failed or inconsistent: mag fusion stops, the
  heading holds on the gyro; a warning.

Texts stay within one STATUSTEXT (50 characters) as PX4's do; the monitor's text just before
names the sensor and the fault. Each acts once, on the failure's edge, through
:meth:`Failsafes.act` (which keeps Land over Return and says what it did); a recovered sensor is
said by the monitor, and re-arms the edge.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mavfc.lib.sensor_checks import fail_text, preflight_text
from mavfc.msgs import NavState, SensorsStatus
from mavfc.params import Param

if TYPE_CHECKING:
    from mavfc.modules.commander import CommanderModule
    from mavfc.modules.commander_failsafes import Failsafes

CBRK_FLIGHTTERM_KEY = 121212

SENSOR_FAILSAFE_PARAMS: tuple[Param, ...] = (
    Param("CBRK_FLIGHTTERM", 0, 0, CBRK_FLIGHTTERM_KEY, "int", "",
          "Circuit breaker for flight termination: 121212 disables it (an invalid attitude then lands "
          "instead of stopping the motors; PX4's default, here 0: see the README)"),
)

_NAMES = ("gyro", "accel", "mag", "baro")


def failed_names(status: SensorsStatus | None) -> tuple[str, ...]:
    """The sensors the monitor declared failed, in ``_NAMES`` order (``SensorsStatus.failed`` for
    each, spelt out: the commander asks twice per 50 Hz step, and the usual answer is none)."""
    if status is None:
        return ()
    s = status
    if (not s.gyro_present or s.gyro_healthy) and (not s.accel_present or s.accel_healthy) and \
            (not s.mag_present or s.mag_healthy) and (not s.baro_present or s.baro_healthy):
        return ()
    return tuple(n for n in _NAMES if s.failed(n))


def sensors_prearm_failure(status: SensorsStatus | None) -> str:
    """PX4's pre-arm text for the first sensor the monitor declared failed ("" when none)."""
    failed = failed_names(status)
    if not failed:
        return ""
    name = failed[0]
    return preflight_text(name, getattr(status, f"{name}_fault"), "")


class SensorFailsafes:
    """Edge state of each sensor; ``step`` runs first in the commander's failsafes."""

    def __init__(self, commander: CommanderModule) -> None:
        self.c = commander
        self._failed: set[str] = set()

    def step(self, fs: Failsafes) -> None:
        c = self.c
        status = c._sensors_t.last
        failed = failed_names(status)
        if not c.armed:
            self._failed = set(failed)  # no edge at arming
            return
        if not failed:  # the usual step: nothing failed, so nothing new (and nothing left to remember)
            self._failed.clear()
            return
        new = [name for name in failed if name not in self._failed]
        self._failed = set(failed)
        if "gyro" in new:
            self._attitude_invalid(fs, fail_text("gyro", status.gyro_fault))  # type: ignore[union-attr]
        elif "accel" in new:
            self._imu_failed(fs, fail_text("accel", status.accel_fault))  # type: ignore[union-attr]
        if "baro" in new:
            c.say(4, "Warning: Baro #0 failed, height from GPS")
        if "mag" in new:
            c.say(4, "Warning: Compass #0 failed, mag fusion stopped")

    def _imu_failed(self, fs: Failsafes, why: str) -> None:
        """Attitude still valid: Land (disarm if still on the ground)."""
        c = self.c
        if not c._in_air():
            c.failsafe = True
            c.say(2, f"Failsafe: {why}, disarm")
            c.set_armed(False, "failsafe")
            return
        fs.act(NavState.AUTO_LAND, why)

    def _attitude_invalid(self, fs: Failsafes, why: str) -> None:
        c = self.c
        if not c._in_air():
            self._imu_failed(fs, why)
            return
        if int(c.cfg["CBRK_FLIGHTTERM"]) != CBRK_FLIGHTTERM_KEY:
            c.failsafe = True
            c.say(0, "Failsafe: attitude invalid, flight termination")  # the cause: the monitor's text
            c.set_armed(False, "flight termination")
            return
        fs.act(NavState.AUTO_LAND, "attitude invalid, no termination")  # CBRK_FLIGHTTERM = 121212
