"""The commander's attitude failure detector (PX4 commander's ``FailureDetector``): what happens when
the vehicle flips over in a mode that controls its attitude.

The detection is :class:`mavfc.lib.failure_detector.AttitudeFailureDetector` (roll or pitch beyond
``FD_FAIL_R`` / ``FD_FAIL_P`` for ``FD_FAIL_R_TTRI`` / ``FD_FAIL_P_TTRI``). What follows is PX4's:

* within ``COM_LKDOWN_TKO`` seconds of takeoff (a tip-over on the way up: a motor, a propeller, a
  wrong mixer): **lockdown**, the motors stop (here: disarm; PX4 keeps the armed flag with the
  outputs off until the land detector disarms, which a stopped vehicle on the ground soon does);
* later in the flight: **flight termination** unless ``CBRK_FLIGHTTERM`` = 121212 (PX4's circuit
  breaker; PX4's default sets it, ours does not, see the README), in which case nothing but the
  emergency STATUSTEXT, as in PX4;
* disarmed, a detected failure (the vehicle on its side or upside down) refuses arming
  ("Preflight Fail: attitude failure (roll)").

Why in the commander: as in PX4, the decision to stop the motors belongs to the one module that
owns arming. Each failure acts once, on its edge; termination cannot be taken over (the vehicle is
disarmed).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mavfc.lib.failure_detector import AttitudeFailureDetector
from mavfc.modules.commander_sensor_failsafes import CBRK_FLIGHTTERM_KEY
from mavfc.params import Param

if TYPE_CHECKING:
    from mavfc.modules.commander import CommanderModule

FAILURE_DETECTOR_PARAMS: tuple[Param, ...] = (
    Param("FD_FAIL_R", 60.0, 0.0, 180.0, "int", "deg", "Roll beyond this (in a mode that controls the attitude) "
          "is a failure (0 = off)"),
    Param("FD_FAIL_P", 60.0, 0.0, 180.0, "int", "deg", "Pitch beyond this (in a mode that controls the attitude) "
          "is a failure (0 = off)"),
    Param("FD_FAIL_R_TTRI", 0.3, 0.02, 5.0, unit="s", description="Time the roll must stay beyond FD_FAIL_R"),
    Param("FD_FAIL_P_TTRI", 0.3, 0.02, 5.0, unit="s", description="Time the pitch must stay beyond FD_FAIL_P"),
    Param("COM_LKDOWN_TKO", 3.0, -1.0, 5.0, unit="s", description="An attitude failure this soon after takeoff "
          "stops the motors (lockdown); 0 or less: off"),
)


class FailureDetectorFailsafe:
    """Edge state of the attitude failure; ``step`` runs with the commander's failsafes."""

    def __init__(self, commander: CommanderModule) -> None:
        self.c = commander
        self.detector = AttitudeFailureDetector()
        self._acted = False
        self._takeoff_us = -1

    def on_params(self) -> None:
        cfg = self.c.cfg
        self.detector.configure(cfg["FD_FAIL_R"], cfg["FD_FAIL_P"], cfg["FD_FAIL_R_TTRI"], cfg["FD_FAIL_P_TTRI"])

    def failed_axis(self) -> str:
        """"roll", "pitch" or "" (the detector's last verdict)."""
        d = self.detector
        return "roll" if d.roll_failed else ("pitch" if d.pitch_failed else "")

    def prearm_failure(self) -> str:
        axis = self.failed_axis()
        return f"Preflight Fail: attitude failure ({axis})" if axis else ""

    def step(self, attitude_controlled: bool) -> None:
        """One commander step: update the detector, and act on a new failure while armed."""
        c = self.c
        now = c.clock.now_us()
        att = c._att_t.last
        roll, pitch = self.detector.update(now, att.q_wxyz if att is not None else None, attitude_controlled)
        land = c._land_t.last
        if not c.armed:
            self._takeoff_us = -1
            self._acted = roll or pitch  # no edge at arming: pre-arm refuses while it lasts
            return
        if self._takeoff_us < 0 and land is not None and not land.landed:
            self._takeoff_us = now
        if not (roll or pitch):
            self._acted = False
            return
        if self._acted:
            return
        self._acted = True
        axis = "roll" if roll else "pitch"
        window = c.cfg["COM_LKDOWN_TKO"]
        if self._takeoff_us >= 0 and window > 0.0 and now - self._takeoff_us < window * 1e6:
            c.failsafe = True
            c.say(0, f"Critical failure detected ({axis}): lockdown")
            c.set_armed(False, "lockdown")
        elif int(c.cfg["CBRK_FLIGHTTERM"]) != CBRK_FLIGHTTERM_KEY:
            c.failsafe = True
            c.say(0, f"Critical failure detected ({axis}): terminate")
            c.set_armed(False, "flight termination")
        else:
            c.say(0, f"Critical failure detected ({axis})")  # the breaker is set: PX4 only says so
