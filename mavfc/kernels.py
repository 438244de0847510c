"""Compiled kernels: the plain-float hot modules, compiled with mypyc when the package is built.

Why: the inner loop and the estimator are plain-float Python by design (numpy is 4-10x slower on
3-vectors), and in CPython that design costs about 23 us per IMU sample, most of it bytecode
dispatch on float arithmetic. mypyc compiles *the same source files*, type-checked by mypy, to C
extensions, with no run-time dependency: the floats become C doubles and the calls C calls. The
inner loop drops to about 9 us and the SIL real-time factor roughly doubles (``mavfc bench``). It
matters most on the Pi, whose core is several times slower than a desktop's.

What stays true:
* the ``.py`` file is the module. A researcher edits it and runs it: an edited kernel, and with it
  the rest of its package's kernels, is loaded from source until the package is reinstalled (the
  build records each source's SHA-256 in ``_kernels.json`` and :func:`guard` compares; a stale
  compiled copy is never used);
* the results are bit for bit the pure-Python ones (IEEE doubles in the same order; the C is
  compiled with ``-ffp-contract=off`` so no fused multiply-add changes a rounding on ARM);
  ``tests/packaging/test_kernels.py`` flies one seeded SIL flight both ways and compares;
* it is optional: ``MAVFC_COMPILE=0`` at install, no C compiler, or a failed build gives the pure
  modules with a warning (``MAVFC_COMPILE=mavfc.frames,mavfc.lib.pid`` compiles only those: a
  quick build, or a kernel under suspicion left out); ``MAVFC_PURE_PYTHON=1`` at run time loads
  the sources (a debugger or a profiler then sees every line);
* only code that does no I/O is a kernel (``KERNELS``): the frames maths, the bus, and the
  strategies and maths in ``mavfc/lib``; ``sim`` lists its own (plant, sensor models, loop).

mypyc's differences from CPython that the kernels respect: a compiled function checks its
arguments' types at the boundary (a list where ``tuple[float, float, float]`` is declared raises
``TypeError``), compiled classes cannot be monkeypatched or given new attributes, and fixed-length
float tuples are stored unboxed, so ``is`` on them compares copies (use ``==``).

This module is loaded by path from ``setup.py`` (the package is not importable while it builds),
so it imports only the standard library at the top.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

#: mavfc's kernels (module names): the frames maths and the bus, the inner loop's laws, the position
#: loop, the ESKF, the IMU vibration metrics (fed every sample).
KERNELS: tuple[str, ...] = (
    "mavfc.frames",
    "mavfc.bus",
    "mavfc.lib.madgwick",
    "mavfc.lib.attitude_control",
    "mavfc.lib.rate_control",
    "mavfc.lib.mixer",
    "mavfc.lib.pid",
    "mavfc.lib.filters",
    "mavfc.lib.thrust_vector",
    "mavfc.lib.position_control",
    "mavfc.lib.eskf_prop",
    "mavfc.lib.eskf_math",
    "mavfc.lib.eskf_state",
    "mavfc.lib.eskf_range",
    "mavfc.lib.eskf_aids",
    "mavfc.lib.eskf",
    "mavfc.lib.vibration",
)
#: written by the build next to the package's ``__init__.py``: ``{"modules": {name: sha256}}``
MANIFEST = "_kernels.json"
PURE_ENV = "MAVFC_PURE_PYTHON"
COMPILE_ENV = "MAVFC_COMPILE"

COMPILED = "compiled"
STALE = "pure: the source changed after the build (reinstall to compile it again)"
GROUP = "_kernels"  # the shared library of a package's kernels: <package>/_kernels__mypyc.*.so


def source_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def source_path(package_dir: Path, name: str) -> Path:
    """``mavfc.lib.pid`` -> ``<package_dir>/lib/pid.py``."""
    return package_dir.joinpath(*name.split(".")[1:]).with_suffix(".py")


def _has_extension(src: Path) -> bool:
    """A compiled module for *this* interpreter beside the source (an .so built for another
    Python version has another suffix and is not one)."""
    return any(src.with_suffix(s).is_file() for s in importlib.machinery.EXTENSION_SUFFIXES)


def is_compiled(module: ModuleType) -> bool:
    """Whether ``module`` as imported is a compiled extension."""
    return str(getattr(module, "__file__", "")).endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))


def load_source(name: str) -> ModuleType:
    """A fresh copy of kernel ``name`` run from its ``.py`` file, outside ``sys.modules``: what
    introspection reads where the compiled one has no signatures (``inspect.signature`` fails
    on compiled functions). Its classes are not the imported module's classes."""
    mod = sys.modules.get(name) or importlib.import_module(name)
    if not is_compiled(mod):
        return mod
    top = importlib.import_module(name.split(".")[0])
    src = source_path(Path(str(top.__file__)).parent, name)
    spec = importlib.util.spec_from_file_location(f"{name}__source", src)
    assert spec is not None and spec.loader is not None
    copy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(copy)
    return copy


# ---------------------------------------------------------------------------------------- run time


class _SourceFirst(importlib.abc.MetaPathFinder):
    """Loads the listed modules from their ``.py`` files even where a compiled copy sits beside
    them (the normal import prefers the extension)."""

    def __init__(self) -> None:
        self.sources: dict[str, Path] = {}

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        src = self.sources.get(name)
        return None if src is None else importlib.util.spec_from_file_location(name, src)


_finder = _SourceFirst()
_status: dict[str, str] = {}


def kernel_state(src: Path, built_hash: str | None, pure: bool) -> str:
    """What :func:`guard` decides for one kernel: :data:`COMPILED`, or why the source is used."""
    if built_hash is None or not _has_extension(src):
        return "pure: not compiled"
    if pure:
        return f"pure: {PURE_ENV} is set"
    if built_hash != source_hash(src):
        return STALE
    return COMPILED


def group_states(states: dict[str, str]) -> dict[str, str]:
    """One stale kernel makes its whole package run from source: inside the shared library the
    compiled kernels call each other directly, so a compiled caller would still run the old code
    of an edited callee (or subclass an old base class)."""
    stale = sorted(n for n, v in states.items() if v == STALE)
    if not stale:
        return states
    why = f"pure: {stale[0]} changed after the build, so its package runs from source (reinstall)"
    return {n: (why if v == COMPILED else v) for n, v in states.items()}


def guard(package_dir: Path, kernels: Iterable[str]) -> None:
    """Called by the package's ``__init__`` before any kernel is imported: every kernel that is
    not compiled from its current source is loaded from the source."""
    try:
        built = json.loads((package_dir / MANIFEST).read_text())["modules"]
    except (OSError, ValueError, KeyError, TypeError):
        built = {}
    if not _has_extension(package_dir / f"{GROUP}__mypyc.py"):  # the kernels' shared library
        built = {}  # (a build that left the modules' stubs without it: nothing of it is usable)
    pure = os.environ.get(PURE_ENV, "") not in ("", "0")
    sources = {name: source_path(package_dir, name) for name in kernels}
    states = group_states({name: kernel_state(src, built.get(name), pure) for name, src in sources.items()})
    for name, state in states.items():
        _status[name] = state
        if state != COMPILED:
            _finder.sources[name] = sources[name]
    if _finder.sources and _finder not in sys.meta_path:
        sys.meta_path.insert(0, _finder)


def status() -> dict[str, str]:
    """Every kernel guarded so far and what is used: ``compiled`` or ``pure: <why>``."""
    return dict(_status)


def summary() -> str:
    """One line for logs and ``mavfc bench``: how many kernels are compiled, and why not the rest."""
    st = status()
    n = sum(v == COMPILED for v in st.values())
    why = sorted({v for v in st.values() if v != COMPILED})
    return f"compiled kernels: {n} of {len(st)}" + (f" ({'; '.join(why)})" if why else "")


# -------------------------------------------------------------------------------------- build time


def extensions(kernel_paths: Sequence[str], package: str) -> list[Any]:
    """mypyc's extensions for ``kernel_paths`` (relative to the current directory, which is the
    setup.py's), or none, with the reason printed: compiling is an optimisation, never a reason
    for an install to fail."""
    if os.environ.get(COMPILE_ENV, "1") == "0":
        print(f"mavfc: {COMPILE_ENV}=0, the kernels stay pure Python", file=sys.stderr)
        return []
    if not kernel_paths:
        return []
    try:
        from mypyc.build import mypycify
    except ImportError:
        print("mavfc: mypyc (mypy) is not installed, the kernels stay pure Python", file=sys.stderr)
        return []
    try:
        # one shared library for the package's kernels, named in the package (``<package>/_kernels__mypyc``,
        # not a hash-named one at the top of site-packages): calls between kernels (the ESKF's
        # class chain, the laws' frames maths) are then C calls; multi_file: one C file per module,
        # compiled side by side. mypy's options first: only the kernels' own type errors stop the
        # compile (the modules they import are read for their types, not judged)
        exts = mypycify(["--follow-imports=silent", "--ignore-missing-imports", *kernel_paths],
                        opt_level="3", group_name=f"{package}.{GROUP}", multi_file=True)
    except BaseException as exc:  # noqa: BLE001 - mypy reports type errors with SystemExit
        print(f"mavfc: compiling the kernels failed ({exc!r}), they stay pure Python", file=sys.stderr)
        return []
    for ext in exts:
        # mypyc writes the group's header beside its C file, build/<package>/, but points the
        # compiler at build/ only (a dotted group name); the modules' C includes it by bare name
        ext.include_dirs = [*ext.include_dirs, os.path.join("build", *package.split("."))]
        ext.optional = True  # a C compiler error is a warning: the module stays pure Python
        ext.extra_compile_args = [*ext.extra_compile_args, "-ffp-contract=off"]
    return exts


#: the setup.py commands that build (pip also runs setup.py for the metadata alone: no mypyc then)
BUILD_COMMANDS = frozenset({"build", "build_ext", "bdist_wheel", "editable_wheel", "develop", "install"})


def selected(kernels: Sequence[str], setting: str | None) -> list[str]:
    """The kernels ``MAVFC_COMPILE`` asks to compile: all (unset, "" or "1"), none ("0"), or the
    comma-separated module names it lists (names that are not this package's kernels are
    ignored, so one setting serves both packages' builds)."""
    if setting is None or setting.strip() in ("", "1"):
        return list(kernels)
    if setting.strip() == "0":
        return []
    wanted = {w.strip() for w in setting.split(",")}
    return [k for k in kernels if k in wanted]


def setup_kwargs(root: Path, package_dir: Path, package: str, kernels: Sequence[str]) -> dict[str, Any]:
    """What a setup.py passes to ``setup()`` for its package's kernels: the ``build_ext`` command
    and, when the command line builds, the extensions (``root`` is the setup.py's folder)."""
    build = bool(BUILD_COMMANDS.intersection(sys.argv[1:]))
    chosen = selected(kernels, os.environ.get(COMPILE_ENV))
    if build and len(chosen) < len(kernels) and os.environ.get(COMPILE_ENV, "").strip() != "0":
        print(f"mavfc: {COMPILE_ENV} selects {len(chosen)} of {package}'s {len(kernels)} kernels", file=sys.stderr)
    exts = extensions(kernel_paths(root, package_dir, chosen), package) if build else []
    return {"cmdclass": {"build_ext": build_ext_command(root, package_dir, package, kernels)}, "ext_modules": exts}


def kernel_paths(root: Path, package_dir: Path, kernels: Iterable[str]) -> list[str]:
    """The kernels' source files relative to ``root`` (the setup.py's folder), as mypyc takes them."""
    return [str(source_path(package_dir, k).relative_to(root)) for k in kernels]


def build_ext_command(root: Path, package_dir: Path, package: str, kernels: Sequence[str]) -> type:
    """A setuptools ``build_ext`` that always rebuilds the kernels (a stale extension must not
    survive a failed compile) and then writes the manifest of what it built, with the source
    hashes: into the checkout for an editable install, into the wheel otherwise."""
    from concurrent.futures import ThreadPoolExecutor

    from setuptools.command.build_ext import build_ext

    class BuildKernels(build_ext):  # type: ignore[misc, valid-type]
        def _manifest(self) -> Path:
            inplace = self.inplace or getattr(self, "editable_mode", False)
            return package_dir / MANIFEST if inplace else Path(self.build_lib, package, MANIFEST)

        def build_extension(self, ext: Any) -> None:
            """The shared library has one C file per kernel: they are compiled side by side (setuptools
            runs extensions in parallel, but the sources of one extension one after the other)."""
            compile_serial = self.compiler.compile
            jobs = int(self.parallel or 1)
            if len(ext.sources) < 2 or jobs < 2:
                super().build_extension(ext)
                return

            def compile_parallel(sources: list[str], *args: Any, **kw: Any) -> list[str]:
                with ThreadPoolExecutor(jobs) as pool:  # each thread waits on its own gcc
                    parts = list(pool.map(lambda src: compile_serial([src], *args, **kw), sources))
                return [obj for part in parts for obj in part]

            self.compiler.compile = compile_parallel
            try:
                super().build_extension(ext)
            finally:
                self.compiler.compile = compile_serial

        def run(self) -> None:
            self.force = True
            self.parallel = self.parallel or os.cpu_count() or 1
            for ext in self.extensions:
                Path(self.get_ext_fullpath(ext.name)).unlink(missing_ok=True)
            super().run()
            built = [e.name for e in self.extensions if Path(self.get_ext_fullpath(e.name)).is_file()]
            mods = write_manifest(self._manifest(), package_dir, package, kernels, built)
            self.announce(f"{package}: compiled {len(mods)} of {len(kernels)} kernels", level=2)

        def get_outputs(self) -> list[str]:
            outs = list(super().get_outputs())
            if not (self.inplace or getattr(self, "editable_mode", False)):
                outs.append(str(self._manifest()))
            return outs

    return BuildKernels


def write_manifest(path: Path, package_dir: Path, package: str, kernels: Iterable[str],
                   built: Iterable[str]) -> dict[str, str]:
    """Record the source hash of every kernel whose extensions were all built (``built``: the
    extensions' full module names: each module's own and the package's shared library)."""
    have = set(built)
    lib = f"{package}.{GROUP}__mypyc"
    mods = {name: source_hash(source_path(package_dir, name)) for name in kernels if name in have and lib in have}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"modules": mods}, indent=1, sort_keys=True) + "\n")
    return mods
