"""The compiled kernels (mavfc/kernels.py): used only when built from the current source, the same
results bit for bit as the pure modules, and the pure modules still tested.

``.ci/run`` sets ``MAVFC_REQUIRE_COMPILED=1``: there a kernel left pure is a failure (the bench
figures in the README are the compiled ones), elsewhere a machine without a C compiler skips."""

from __future__ import annotations

import importlib
import importlib.machinery
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sim
from mavfc import kernels

ROOT = Path(__file__).resolve().parents[2]
ALL = {**{k: ROOT / "mavfc" for k in kernels.KERNELS}, **{k: ROOT / "sim" for k in sim.KERNELS}}
_SO = importlib.machinery.EXTENSION_SUFFIXES[0]


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != kernels.PURE_ENV}
    env.update(PYTHONPATH=str(ROOT), **extra)
    return env


def _all_compiled() -> bool:
    return all(v == kernels.COMPILED for v in kernels.status().values())


needs_compiled = pytest.mark.skipif(not _all_compiled() and not os.environ.get("MAVFC_REQUIRE_COMPILED"),
                                    reason="kernels not compiled here (no C compiler, or MAVFC_COMPILE=0)")


def test_kernel_state_decides_from_the_build_the_source_and_the_switch(tmp_path: Path) -> None:
    src = tmp_path / "law.py"
    src.write_text("X = 1\n")
    h = kernels.source_hash(src)
    assert kernels.kernel_state(src, None, False) == "pure: not compiled"
    assert kernels.kernel_state(src, h, False) == "pure: not compiled"  # recorded, but no extension here
    src.with_suffix(_SO).write_bytes(b"")
    assert kernels.kernel_state(src, h, False) == kernels.COMPILED
    assert kernels.kernel_state(src, h, True).startswith(f"pure: {kernels.PURE_ENV}")
    src.write_text("X = 2\n")  # edited after the build: the compiled copy is stale
    assert "source changed" in kernels.kernel_state(src, h, False)


def test_one_stale_kernel_sends_its_whole_package_to_the_sources() -> None:
    # compiled callers inside the shared library would still call the old compiled callee
    st = {"p.a": kernels.COMPILED, "p.b": kernels.STALE, "p.c": "pure: not compiled"}
    out = kernels.group_states(st)
    assert out["p.b"] == kernels.STALE and out["p.c"] == "pure: not compiled"
    assert out["p.a"].startswith("pure: p.b changed")
    assert kernels.group_states({"p.a": kernels.COMPILED}) == {"p.a": kernels.COMPILED}


def test_mavfc_compile_selects_all_none_or_the_listed_kernels() -> None:
    ks = ("p.a", "p.b", "p.c")
    assert kernels.selected(ks, None) == kernels.selected(ks, "1") == kernels.selected(ks, " ") == list(ks)
    assert kernels.selected(ks, "0") == []
    assert kernels.selected(ks, "p.c, p.a,q.other") == ["p.a", "p.c"]  # the package's order; others ignored


def test_every_kernel_is_guarded_and_in_the_build_list() -> None:
    assert set(kernels.status()) == set(ALL)
    for name, pkg in ALL.items():
        assert kernels.source_path(pkg, name).is_file(), name


@needs_compiled
def test_the_kernels_are_compiled_and_imported_compiled() -> None:
    assert _all_compiled(), kernels.summary()
    for name in ALL:
        assert kernels.is_compiled(importlib.import_module(name)), name
    # and each build compiled exactly the list its package guards (sim/setup.py keeps its own copy)
    for pkg in {ROOT / "mavfc", ROOT / "sim"}:
        built = json.loads((pkg / kernels.MANIFEST).read_text())["modules"]
        assert set(built) == {k for k, p in ALL.items() if p == pkg}, pkg


def test_pure_python_switch_loads_the_sources() -> None:
    code = ("import sim, mavfc.kernels as k, mavfc.lib.madgwick as m, sim.dynamics as d; "
            "print(m.__file__, d.__file__); print(k.summary())")
    r = subprocess.run([sys.executable, "-c", code], env=_env(**{kernels.PURE_ENV: "1"}),
                       capture_output=True, text=True, timeout=60, check=True)
    files, summary = r.stdout.splitlines()
    assert all(f.endswith(".py") for f in files.split()), files
    assert summary.startswith("compiled kernels: 0 of")


_FLIGHT = """
import hashlib, struct
from mavfc.msgs import CommandId, NavState, PilotSetpoint, VehicleCommand
from sim.sil import Sil, SilConfig
h = hashlib.sha256()
for feedback in ("estimator", "sensors"):
    sil = Sil(SilConfig(rate_hz=250, feedback=feedback, seed=3))
    sil.run_for(0.5)
    now = sil.clock.now_us()
    sp = sil.bus.publication("pilot_setpoint")
    sp.publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
    cmd = sil.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    for k in range(1500):
        sil.step()
        if k % 50 == 0:
            now = sil.clock.now_us()
            sp.publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0) if k < 700 else (1.5, -1.0, -2.5)))
        h.update(struct.pack("4d", *sil.sim._cmd))
    h.update(repr(sil.sim.truth()).encode())
print(h.hexdigest())
"""


@pytest.mark.slow
@needs_compiled
def test_compiled_and_pure_fly_bit_for_bit_the_same() -> None:
    # GIVEN one seeded SIL flight (takeoff, hold, a step; ESKF and Madgwick feedback), run once
    # with the compiled kernels and once from the sources
    def fly(**env: str) -> str:
        r = subprocess.run([sys.executable, "-c", _FLIGHT], env=_env(**env), capture_output=True, text=True,
                           timeout=300, check=True)
        return r.stdout.strip()

    # THEN every motor command of every step and the final state are the same bits
    assert fly() == fly(**{kernels.PURE_ENV: "1"})


@pytest.mark.slow
@needs_compiled
def test_the_pure_modules_pass_the_lib_tests() -> None:
    # The suite runs on the compiled kernels; their sources (what a researcher edits, and what a
    # machine without a compiler runs) pass the same unit tests.
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "tests" / "lib"),
                        str(ROOT / "tests" / "contracts")], env=_env(**{kernels.PURE_ENV: "1"}), cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
