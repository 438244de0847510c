"""A short in-process SIL flight with the logger (takeoff to 2 m in POSCTL, hover, disarm)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mavfc.modules.logger import LoggerConfig, LoggerModule
from mavfc.msgs import CommandId, NavState
from sim.experiments import Pilot
from sim.sil import Sil, SilConfig


def make_sil(log_dir: Path, params: dict[str, float] | None = None, feedback: str = "sensors",
             sil_config: dict[str, Any] | None = None, **cfg_kwargs: Any) -> tuple[Sil, Pilot, LoggerConfig]:
    """``sil_config``: more SilConfig fields (wind, seed, ...); ``cfg_kwargs``: LoggerConfig's."""
    cfg = LoggerConfig(log_dir=log_dir, **cfg_kwargs)
    sil = Sil(SilConfig(feedback=feedback, params=dict(params or {}), **(sil_config or {})),
              extra_modules=[LoggerModule.configure(cfg)])
    cfg.groundtruth = sil.sim.truth
    return sil, Pilot(sil), cfg


def fly(sil: Sil, pilot: Pilot, hover_s: float = 6.0, alt_m: float = 2.0,
        legs: Sequence[tuple[float, float]] = (), leg_s: float = 6.0) -> None:
    """Arm in POSCTL with a 2 m position setpoint (the experiments' takeoff), hover, fly to each
    (north, east) of ``legs`` for ``leg_s``, disarm."""
    n = [0]

    def tick(_s: Sil) -> None:
        n[0] += 1
        if n[0] % 25 == 0:
            pilot.refresh()

    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -alt_m), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(hover_s, tick)
    for north, east in legs:
        pilot.set(position_ned_m=(north, east, -alt_m), yaw_rad=0.0)
        sil.run_for(leg_s, tick)
    pilot.command(CommandId.ARM_DISARM, 0.0, 21196.0)  # forced disarm (in the air: the test wants the log closed)
    sil.run_for(0.2)
