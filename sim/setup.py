"""Build hook of mavfc-sim (metadata is in pyproject.toml): compiles the simulator's kernels, the
plant and the sensor models (:data:`KERNELS`), with mypyc as mavfc does (``mavfc/kernels.py``
says why and how). The build helper is mavfc's, loaded by path from the source tree this folder
sits in; built from anywhere else, the simulator stays pure Python."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from setuptools import setup

ROOT = Path(__file__).resolve().parent
KERNELS = ("sim.dynamics", "sim.sensors", "sim.sitl")  # the same list as sim/__init__.py's
_HELPER = ROOT.parent / "mavfc" / "kernels.py"
_BUILDS = {"build", "build_ext", "bdist_wheel", "editable_wheel", "develop", "install"}

if _HELPER.is_file():
    spec = importlib.util.spec_from_file_location("_mavfc_kernels", _HELPER)
    assert spec is not None and spec.loader is not None
    k = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(k)
    exts = k.extensions(k.kernel_paths(ROOT, ROOT, KERNELS), "sim") if _BUILDS & set(sys.argv[1:]) else []
    setup(cmdclass={"build_ext": k.build_ext_command(ROOT, ROOT, "sim", KERNELS)}, ext_modules=exts)
else:
    setup()
