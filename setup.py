"""Build hook: generate the MAVLink dialect when the package is built (metadata is in pyproject.toml).

``build_py`` runs mavgen on ``dialects/mavfc.xml`` (via ``mavfc/mavlink_dialect/build.py``, loaded
by path because the ``mavfc`` package is not importable while it is being built) and byte-compiles
the result:

- wheel / ``pip install .``: into the build tree, so the wheel carries
  ``mavfc/mavlink_dialect/_generated/mavfc_v20.py`` and pip byte-compiles it at install time
  (pip does by default; with uv pass ``--compile-bytecode``);
- editable install (``pip install -e .``): setuptools runs ``build_py`` with ``editable_mode`` set
  and maps the package to the source tree, so the module is written into the checkout, where
  ``mavfc.mavlink_dialect`` also keeps it current when the XML changes.

``build_ext`` compiles the kernels (``mavfc/kernels.py``: the plain-float hot modules) with mypyc
beside their sources, and records what it compiled in ``mavfc/_kernels.json``. Compiling is
optional: ``MAVFC_COMPILE=0``, no mypy or no C compiler leaves the pure modules, with a warning.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _dialect_build():
    return _load("_mavfc_dialect_build", ROOT / "mavfc/mavlink_dialect/build.py")


KERNELS = _load("_mavfc_kernels", ROOT / "mavfc/kernels.py")


class BuildPyWithDialect(build_py):
    """``build_py`` plus the generated dialect module."""

    def run(self) -> None:
        super().run()
        b = _dialect_build()
        pkg = Path("mavfc", "mavlink_dialect", b.GENERATED_DIR)
        out = ROOT / pkg if self.editable_mode else Path(self.build_lib) / pkg
        # Bytecode only for the editable case (the checkout is where the module is imported from);
        # a wheel ships the source and pip byte-compiles it for the target interpreter at install.
        path = b.generate(out, ROOT / "dialects" / f"{b.DIALECT_NAME}.xml", compile_bytecode=self.editable_mode)
        self.announce(f"generated the MAVLink dialect: {path}", level=2)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        # Declared so setuptools (and the wheel's RECORD) know about the generated file.
        outs = list(super().get_outputs(include_bytecode))
        if not self.editable_mode:
            outs.append(str(Path(self.build_lib, "mavfc", "mavlink_dialect", "_generated", "mavfc_v20.py")))
        return outs


_KERNELS = KERNELS.setup_kwargs(ROOT, ROOT / "mavfc", "mavfc", KERNELS.KERNELS)
setup(cmdclass={"build_py": BuildPyWithDialect, **_KERNELS["cmdclass"]}, ext_modules=_KERNELS["ext_modules"])
