"""mavfc: a modular, MAVLink-native quadcopter autopilot (see docs/ARCHITECTURE.md)."""

from pathlib import Path as _Path

from mavfc import kernels as _kernels

__version__ = "0.1.0"

# Before any kernel is imported: a compiled kernel is used only if it was built from the source
# that is there now (mavfc/kernels.py says why and how to turn it off).
_kernels.guard(_Path(__file__).resolve().parent, _kernels.KERNELS)
