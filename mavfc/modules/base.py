"""The shape every module has (PX4's module header, in Python).

A module is one small class whose contract is visible at the top:

* ``TRIGGER``: the topic whose publication runs :meth:`Module.run` (synchronously, on the bus), or
  ``None`` for a module the scheduler runs at ``RATE_HZ`` (IMU polling, commander, MAVLink I/O);
* ``SUBSCRIBES``: topics it polls; ``PUBLISHES``: topics it writes;
* ``PARAMS``: the parameters it owns, with metadata. A module reads only these (:meth:`Module.p`
  refuses any other name, as ``sub``/``pub`` refuse undeclared topics); a value several modules
  need has one owner and reaches the others on the bus (``hover_thrust_estimate``,
  ``navigator_defaults``). Values are copied in :meth:`Module.on_params`, not read every tick.

A contract test reads these declarations to check the wiring and draw the module graph.
Maths lives in :mod:`mavfc.lib`; a module only moves data between the bus and its lib object.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from mavfc.bus import Bus
from mavfc.clock import Clock
from mavfc.hal.base import Hal
from mavfc.msgs import StatusText
from mavfc.params import Param, ParamRegistry


@dataclass
class ModuleContext:
    bus: Bus
    params: ParamRegistry
    clock: Clock
    hal: Hal
    # Time for timeouts that concern outside peers (GCS link loss, offboard setpoint loss). In SIL
    # faster than real time it is the wall clock, so real clients keep working at any speed; on
    # hardware it is the same monotonic clock as ``clock``.
    peer_clock: Clock | None = None

    def __post_init__(self) -> None:
        if self.peer_clock is None:
            self.peer_clock = self.clock


class Module:
    NAME: ClassVar[str] = ""
    TRIGGER: ClassVar[str | None] = None
    RATE_HZ: ClassVar[float] = 0.0
    RATE_PARAM: ClassVar[str | None] = None  # parameter that sets RATE_HZ at run time, if any
    SUBSCRIBES: ClassVar[tuple[str, ...]] = ()
    PUBLISHES: ClassVar[tuple[str, ...]] = ()
    PARAMS: ClassVar[tuple[Param, ...]] = ()

    def __init__(self, ctx: ModuleContext) -> None:
        self.ctx = ctx
        self.bus = ctx.bus
        self.params = ctx.params
        self.clock = ctx.clock
        self.hal = ctx.hal
        self.peer_clock: Clock = ctx.peer_clock or ctx.clock
        self.errors = 0  # exceptions caught by the scheduler around run()
        self._declared = frozenset(p.name for p in self.PARAMS)
        self.cfg: dict[str, float] = {}  # declared values as of the last on_params (see copy_params)
        self._say_pub: Any = None  # the statustext publication, made on the first say()

    def sub(self, topic: str) -> Any:
        if topic != self.TRIGGER and topic not in self.SUBSCRIBES:
            raise KeyError(f"{self.NAME}: subscribes to undeclared topic {topic!r}")
        return self.bus.subscription(topic)

    def pub(self, topic: str) -> Any:
        if topic not in self.PUBLISHES:
            raise KeyError(f"{self.NAME}: publishes undeclared topic {topic!r}")
        return self.bus.publication(topic)

    def say(self, severity: int, text: str) -> None:
        """A STATUSTEXT from this module (which declares ``statustext`` in PUBLISHES); severity is
        MAV_SEVERITY's (2 critical, 4 warning, 6 info)."""
        if self._say_pub is None:
            self._say_pub = self.pub("statustext")
        now = self.clock.now_us()
        self._say_pub.publish(StatusText(now, now, severity, text))

    def p(self, name: str) -> float:
        """A parameter this module declares (another module's is refused: it has one owner)."""
        if name not in self._declared:
            raise KeyError(f"{self.NAME}: reads undeclared parameter {name!r}")
        return self.params.get(name)

    def copy_params(self) -> dict[str, float]:
        """Every declared value now; ``on_params`` keeps the copy so ``run`` reads no registry."""
        return {name: self.params.get(name) for name in self._declared}

    def on_params(self) -> None:
        """Copy parameter values into the lib object. Called at start and after every change."""

    def run(self) -> None:
        raise NotImplementedError

    def rate_hz(self) -> float:
        return float(self.params.get(self.RATE_PARAM)) if self.RATE_PARAM else self.RATE_HZ
