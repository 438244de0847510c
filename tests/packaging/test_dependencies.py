"""Each distribution's runtime dependencies are exactly what its code imports (AST scan, nothing
run), its package list is complete, and the entry points sit with the code they load.

- mavfc (``pyproject.toml``): what ``mavfc/`` imports; a Pi install gets this and nothing else;
- mavfc-sim (``sim/pyproject.toml``): what ``sim/`` imports;
- mavfc-gcs-tools (``gcs_tools/pyproject.toml``): what ``gcs_tools/`` imports;
- the ``test`` extra: whatever ``tests/`` imports that the three distributions do not provide.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.packaging.imports import REPO, dist_of, normalize, pyproject, requirement_name, third_party_imports

DISTS = {  # source folder -> (pyproject, its own top-level package)
    "mavfc": (REPO / "pyproject.toml", "mavfc"),
    "sim": (REPO / "sim" / "pyproject.toml", "sim"),
    "gcs_tools": (REPO / "gcs_tools" / "pyproject.toml", "gcs_tools"),
}
# Declared ahead of the code that imports it: excused from "unused" only while that code's folder
# is absent, so the excuse ends by itself when the code lands (and fails if it still does not use it).
PENDING_USE: dict[str, dict[str, tuple[str, str]]] = {}
# Files the build loads (setup.py's helpers): their imports are build requirements
# ([build-system].requires), not run-time ones. mavfc/kernels.py imports mypyc and setuptools only
# inside its build-time functions.
BUILD_FILES = {"mavfc/kernels.py", "sim/setup.py"}
# Test requirements used as commands, not imports.
TEST_TOOLS = {"ruff": ".ci/run runs `ruff check`"}


def _declared(meta: dict, include_extras: bool) -> dict[str, str]:
    reqs = {requirement_name(r): r for r in meta["project"].get("dependencies", [])}
    if include_extras:
        for extra, extra_reqs in meta["project"].get("optional-dependencies", {}).items():
            if extra != "test":
                reqs.update({requirement_name(r): f"{r} [{extra}]" for r in extra_reqs})
    return reqs


@pytest.mark.parametrize("folder", sorted(DISTS))
def test_every_import_is_declared(folder: str) -> None:
    path, own = DISTS[folder]
    meta = pyproject(path)
    core = set(_declared(meta, include_extras=False))
    every = set(_declared(meta, include_extras=True))
    build = {normalize(requirement_name(r)) for r in meta["build-system"]["requires"]}
    missing = []
    for imp in third_party_imports(REPO / folder, local={own}):
        dist = dist_of(imp.name)
        if str(imp.file.relative_to(REPO)) in BUILD_FILES and normalize(dist) in build:
            continue
        if dist not in (every if imp.optional else core):
            where = f"{imp.file.relative_to(REPO)}:{imp.line}"
            kind = "optional import (an extra would do)" if imp.optional else "import"
            missing.append(f"{where}: {kind} of {imp.name!r} (distribution {dist!r}) not declared in {path.name}")
    assert not missing, "\n".join(missing)


@pytest.mark.parametrize("folder", sorted(DISTS))
def test_every_declared_dependency_is_imported(folder: str) -> None:
    path, own = DISTS[folder]
    used = {dist_of(i.name) for i in third_party_imports(REPO / folder, local={own})}
    excused = {normalize(k) for k, (where, _why) in PENDING_USE.get(folder, {}).items() if not (REPO / where).exists()}
    unused = [f"{req} is declared in {path.relative_to(REPO)} but nothing in {folder}/ imports it"
              for name, req in _declared(pyproject(path), include_extras=True).items()
              if name not in used and name not in excused]
    assert not unused, "\n".join(unused)


def test_the_test_extra_covers_the_tests() -> None:
    meta = pyproject(REPO / "pyproject.toml")
    test_reqs = {requirement_name(r) for r in meta["project"]["optional-dependencies"]["test"]}
    provided = set(test_reqs)
    for path, _ in DISTS.values():  # the dev install puts all three distributions in the venv
        m = pyproject(path)
        provided |= {normalize(m["project"]["name"])} | set(_declared(m, include_extras=True))
    tests = REPO / "tests"
    local = {"tests"} | {p.stem for p in tests.rglob("*.py")} | {p.name for p in tests.rglob("*") if p.is_dir()}
    used = set()
    missing = []
    for imp in third_party_imports(tests, local=local):
        dist = dist_of(imp.name)
        used.add(dist)
        if dist not in provided:
            missing.append(f"{imp.file.relative_to(REPO)}:{imp.line}: {imp.name!r} ({dist}) is not in [test]")
    assert not missing, "\n".join(missing)
    unused = test_reqs - used - set(TEST_TOOLS)
    assert not unused, f"[test] requirements nothing in tests/ imports: {sorted(unused)}"


@pytest.mark.parametrize("folder", ["sim", "gcs_tools"])
def test_package_list_is_complete(folder: str) -> None:
    """sim/ and gcs_tools/ are their own project roots (package-dir maps the package to "."), so
    setuptools cannot discover their subpackages: the list in their pyproject must be complete."""
    path, own = DISTS[folder]
    tool = pyproject(path)["tool"]["setuptools"]
    assert tool["package-dir"] == {own: "."}
    root = REPO / folder
    found = {".".join([own, *p.parent.relative_to(root).parts]) for p in root.rglob("__init__.py")
             if not {"build", "_generated"}.intersection(p.relative_to(root).parts)
             and not any(x.endswith(".egg-info") for x in p.relative_to(root).parts)}
    data = {p for p in tool["packages"] if p not in found}  # data-only folders listed as packages
    assert found <= set(tool["packages"]), f"missing from packages: {sorted(found - set(tool['packages']))}"
    for pkg in data:
        d = root.joinpath(*pkg.split(".")[1:])
        assert d.is_dir() and not list(d.glob("*.py")), f"{pkg}: listed but not a data folder"


def test_entry_points_sit_with_the_simulator() -> None:
    top = pyproject(REPO / "pyproject.toml")["project"]
    sim = pyproject(REPO / "sim" / "pyproject.toml")["project"]
    assert "mavfc.commands" not in top.get("entry-points", {})  # a Pi install has no sim commands
    assert sim["entry-points"]["mavfc.commands"] == {"sim": "sim.cli:register"}
    assert sim["entry-points"]["mavfc.emulators"] == {"chips": "sim.chips.emulation:make_emulation"}
    assert top["scripts"] == {"mavfc": "mavfc.cli:main"}
    versions = {pyproject(p)["project"]["version"] for p, _ in DISTS.values()}
    assert len(versions) == 1  # released together; mavfc-sim pins mavfc==<this version>
    assert f"mavfc=={top['version']}" in sim["dependencies"][0].replace(" ", "")


def test_the_top_level_package_excludes_the_simulator() -> None:
    find = pyproject(REPO / "pyproject.toml")["tool"]["setuptools"]["packages"]["find"]
    assert find["include"] == ["mavfc", "mavfc.*"]


def test_the_dialect_build_helper_needs_only_the_stdlib_and_pymavlink() -> None:
    """setup.py loads build.py by path before mavfc is importable; pymavlink is a build requirement."""
    helper = REPO / "mavfc" / "mavlink_dialect"
    imports = {i.name for i in third_party_imports(helper, local=set()) if i.file.name == "build.py"}
    assert imports == {"pymavlink"}
    requires = {requirement_name(r) for r in pyproject(REPO / "pyproject.toml")["build-system"]["requires"]}
    assert "pymavlink" in requires
    assert Path(REPO / "setup.py").read_text().count("build.py") >= 1
