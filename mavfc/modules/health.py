"""Health monitor: publishes the HAL's view of every device as ``sensor_health``, about 10 Hz.

TRIGGER: none (scheduled, ``RATE_HZ``).  SUBSCRIBES: nothing.  PUBLISHES: ``sensor_health``.
PARAMS: none.

Why a module of its own: the drivers know when a chip is missing, failing or stuck (they count
bus errors and compare samples); the commander's pre-arm checks and SYS_STATUS need that on the
bus, not by reaching into the HAL. Polling ``hal.health()`` at 10 Hz keeps driver bookkeeping off
the inner loop and is fast enough for a pre-arm check or a failsafe.

A HAL without a ``health`` callable publishes nothing: no information is not "healthy", and the
consumers must not be told otherwise.
"""

from __future__ import annotations

from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import SensorHealth


class HealthModule(Module):
    NAME = "health"
    TRIGGER = None
    RATE_HZ = 10.0
    PUBLISHES = ("sensor_health",)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._pub = self.pub("sensor_health")
        self._health = self.hal.health

    def run(self) -> None:
        if self._health is None:
            return
        devices = tuple(self._health())
        now = self.clock.now_us()
        self._pub.publish(SensorHealth(now, now, devices))
