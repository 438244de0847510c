"""mavfc's built-in simulator: a 6-DOF quadcopter plant, seeded sensor models and a lockstep
SIL adapter that implements :class:`mavfc.hal.base.Hal`.

Layers (each imports only the ones above it):

* :mod:`sim.vehicle`  - vehicle constants from ``sim/vehicles/<name>.toml`` (frozen dataclasses).
* :mod:`sim.dynamics` - the pure plant (imports nothing from mavfc): per-motor commands in, state out.
* :mod:`sim.sensors`  - IMU / mag / baro / GPS / battery models producing HAL sample types.
* :mod:`sim.sitl`     - :class:`Simulator`: fixed-step physics advanced by the caller's clock.
* :mod:`sim.plant_bench` - speed / accuracy report (``python -m sim.plant_bench``), not imported here.

``mavfc`` never imports ``sim``, so the autopilot runs on the Pi without it.
"""

from pathlib import Path as _Path

from mavfc import kernels as _kernels

#: the simulator's compiled kernels (sim/setup.py builds them; mavfc/kernels.py says why and how)
KERNELS = ("sim.dynamics", "sim.sensors", "sim.sitl")
_kernels.guard(_Path(__file__).resolve().parent, KERNELS)

from .dynamics import Dynamics, QuadState, Wind  # noqa: E402  (after the guard)
from .sitl import Simulator, SimulatorConfig, run_open_loop  # noqa: E402
from .vehicle import VehicleParams, load_vehicle  # noqa: E402

__all__ = [
    "Dynamics",
    "QuadState",
    "Simulator",
    "SimulatorConfig",
    "VehicleParams",
    "Wind",
    "load_vehicle",
    "run_open_loop",
]
