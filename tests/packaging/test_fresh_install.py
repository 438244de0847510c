"""A fresh venv, as on the Pi: ``pip install .`` (the top level only, no simulator) gives a working
``mavfc`` whose dialect import writes nothing and compiles nothing; the developers' editable
install generates the dialect into the checkout and brings the simulator's commands.

The source tree is copied first so the build never touches the checkout (no build/, no egg-info, no
stale generated module reused). Dependencies come from pip's cache / the configured indexes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavfc.kernels import KERNELS
from tests.packaging.imports import REPO

WHEEL_KERNELS = ("mavfc.frames", "mavfc.lib.madgwick")  # what the wheel test compiles (MAVFC_COMPILE)

pytestmark = [pytest.mark.packaging, pytest.mark.slow, pytest.mark.e2e]

_IGNORE = shutil.ignore_patterns(".git", "build", "dist", "*.egg-info", "_generated", "__pycache__", ".venv",
                                 ".mavfc", "experiments_out", ".pytest_cache", ".ruff_cache", "*.pyc", "*.so",
                                 "_kernels.json", ".mypy_cache")
# Fails the import if the generated dialect had to be compiled from source (bytecode missing or stale).
_NO_COMPILE = """
import importlib._bootstrap_external as be
_orig = be.SourceLoader.source_to_code
def _guard(self, data, path, *a, **k):
    if "mavfc_v20" in str(path):
        raise AssertionError(f"compiled from source at import: {path}")
    return _orig(self, data, path, *a, **k)
be.SourceLoader.source_to_code = _guard
"""


class Venv:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.bin = root / "bin"
        self.home = root.parent / "home"
        self.home.mkdir()

    def env(self) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE",
                                                                 "VIRTUAL_ENV", "PYTHONHOME")}
        # HOME / XDG_CACHE_HOME private and empty, so a write into a user cache would show.
        env.update(HOME=str(self.home), XDG_CACHE_HOME=str(self.home / ".cache"), PIP_CACHE_DIR=_pip_cache())
        return env

    def run(self, *args: str, cwd: Path | None = None, check: bool = True,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
        p = subprocess.run(args, cwd=cwd or self.home, env={**self.env(), **(env or {})}, capture_output=True,
                           text=True, timeout=600)
        if check and p.returncode != 0:
            raise AssertionError(f"{' '.join(args)} -> {p.returncode}\n{p.stdout}\n{p.stderr}")
        return p

    def pip_install(self, *args: str, compile_kernels: str = "1") -> None:
        """``compile_kernels``: MAVFC_COMPILE ("1" all, "0" none, or a list of kernels)."""
        self.run(str(self.bin / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check", *args,
                 env={"MAVFC_COMPILE": compile_kernels})

    def python(self, code: str, check: bool = True) -> subprocess.CompletedProcess[str]:
        return self.run(str(self.bin / "python"), "-c", code, check=check)

    def site_packages(self) -> Path:
        return Path(self.python("import sysconfig; print(sysconfig.get_paths()['purelib'])").stdout.strip())


def _pip_cache() -> str:
    """pip's usual cache (shared with the developer's installs), so a rerun downloads nothing."""
    return os.environ.get("PIP_CACHE_DIR") or str(Path.home() / ".cache" / "pip")


def _snapshot(*roots: Path) -> dict[str, tuple[int, int]]:
    out = {}
    for root in roots:
        for dirpath, dirnames, filenames in os.walk(root):
            for name in [*filenames, *dirnames]:
                p = Path(dirpath, name)
                st = p.lstat()
                out[str(p)] = (st.st_size, st.st_mtime_ns if p.is_file() else 0)
    return out


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Venv]:
    base = tmp_path_factory.mktemp("fresh")
    subprocess.run([sys.executable, "-m", "venv", str(base / "venv")], check=True, timeout=300)
    yield Venv(base / "venv")


def _copy_tree(dst: Path) -> Path:
    shutil.copytree(REPO, dst, ignore=_IGNORE, symlinks=True)
    return dst


def test_pip_install_dot_is_the_vehicle_only_and_its_import_writes_nothing(venv: Venv, tmp_path: Path) -> None:
    src = _copy_tree(tmp_path / "src")
    # Two kernels, not all 18: the wheel's packaging of compiled kernels (extensions, shared library,
    # manifest) is the same for one as for all, and compiling all of them takes a minute here. CI's
    # own developer install compiles every kernel, and test_kernels fails if one was left pure.
    venv.pip_install(str(src), compile_kernels=",".join(WHEEL_KERNELS))
    site = venv.site_packages()
    generated = site / "mavfc" / "mavlink_dialect" / "_generated" / "mavfc_v20.py"
    assert generated.is_file(), "the wheel must carry the generated dialect"
    assert not (site / "mavfc" / "mavlink_dialect" / "xml").exists()

    before = _snapshot(venv.root, venv.home)
    p = venv.python(_NO_COMPILE + "import mavfc.mavlink_dialect as d\nprint(d.module_path())\n"
                    "print(d.mavlink.MAVLINK_MSG_ID_PROTOCOL_VERSION)")
    assert p.stdout.split() == [str(generated), "300"]
    help_ = venv.run(str(venv.bin / "mavfc"), "--help")
    params = venv.run(str(venv.bin / "mavfc"), "params")
    after = _snapshot(venv.root, venv.home)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"running mavfc wrote into the install or $HOME: {changed}"

    assert "params" in help_.stdout and "sil" not in help_.stdout.split()
    assert "plugin" not in help_.stderr  # no half-installed simulator plugin complaining
    assert "SYS_AUTOSTART" in params.stdout and "MPC_XY_CRUISE" in params.stdout
    # the wheel carries the compiled kernels, and the installed mavfc uses them
    k = venv.python("import mavfc.kernels as k, mavfc.lib.madgwick as m, mavfc.lib.pid as p\n"
                    "print(k.summary()); print(m.__file__); print(p.__file__)")
    summary, madgwick, pid = k.stdout.splitlines()
    n = len(WHEEL_KERNELS)
    assert summary == f"compiled kernels: {n} of {len(KERNELS)} (pure: not compiled)", summary
    assert madgwick.startswith(str(site)) and not madgwick.endswith(".py"), madgwick
    assert pid == str(site / "mavfc" / "lib" / "pid.py")  # not selected: its source
    for pkg in ("sim", "gcs_tools"):
        r = venv.python(f"import {pkg}", check=False)
        assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr, pkg
    names = venv.python("import importlib.metadata as m; print(sorted(d.metadata['Name'] for d in m.distributions()))")
    assert "mavfc-sim" not in names.stdout and "mavsdk" not in names.stdout

    # `mavfc run` works without the simulator; --emulate says what to install
    venv.run(str(venv.bin / "mavfc"), "run", "--help")
    configs = sorted((src / "mavfc").rglob("examples/*.toml"))
    assert configs, "no example vehicle config to try --emulate with"
    r = venv.run(str(venv.bin / "mavfc"), "run", "--config", str(configs[0]), "--emulate", check=False)
    assert r.returncode != 0, r.stdout + r.stderr
    assert "mavfc-sim" in r.stdout + r.stderr, r.stdout + r.stderr  # says what to install


def test_editable_dev_install_generates_into_the_checkout(venv: Venv, tmp_path: Path) -> None:
    src = _copy_tree(tmp_path / "src")
    # (the kernels are compiled by the wheel test and by the developer install of CI itself)
    venv.pip_install("-e", str(src), "-e", str(src / "sim"), compile_kernels="0")
    generated = src / "mavfc" / "mavlink_dialect" / "_generated" / "mavfc_v20.py"
    assert generated.is_file(), "pip install -e must generate the dialect into the checkout"
    p = venv.python(_NO_COMPILE + "import mavfc.mavlink_dialect as d, sim\nprint(d.module_path())\n"
                    "print(sim.__file__)")
    assert p.stdout.split() == [str(generated), str(src / "sim" / "__init__.py")]
    help_ = venv.run(str(venv.bin / "mavfc"), "--help")
    assert {"sil", "experiment", "bench"} <= set(help_.stdout.split()), help_.stdout
    # The checkout keeps the module current: a changed XML regenerates it at the next import.
    xml = src / "dialects" / "minimal.xml"
    xml.write_text(xml.read_text() + "\n<!-- edited -->\n")
    old = generated.read_text().splitlines()[0]
    venv.python("import mavfc.mavlink_dialect")
    assert generated.read_text().splitlines()[0] != old
