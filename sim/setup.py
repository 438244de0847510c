"""Build hook of mavfc-sim (metadata is in pyproject.toml): compiles the simulator's kernels, the
plant, the sensor models and the simulator loop (:data:`KERNELS`), with mypyc as mavfc does (``mavfc/kernels.py``
says why and how). The build helper is mavfc's, loaded by path from the source tree this folder
sits in; built from anywhere else, the simulator stays pure Python."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import setup

ROOT = Path(__file__).resolve().parent
# the same list as sim/__init__.py's (tests/packaging/test_kernels.py checks the build's manifest)
KERNELS = ("sim.dynamics", "sim.sensors", "sim.sitl")
_HELPER = ROOT.parent / "mavfc" / "kernels.py"

if _HELPER.is_file():
    spec = importlib.util.spec_from_file_location("_mavfc_kernels", _HELPER)
    assert spec is not None and spec.loader is not None
    k = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(k)
    setup(**k.setup_kwargs(ROOT, ROOT, "sim", KERNELS))
else:
    setup()
