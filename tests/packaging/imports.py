"""What a source tree imports, found with the AST (no code is run), for the dependency tests.

An import is *optional* when it sits in a ``try`` whose handlers catch ImportError (or
ModuleNotFoundError, or Exception), or is a ``pytest.importorskip("name")``: the code works without
it, so an optional extra may provide it. Every other import, at module level or inside a function
(a lazy import still runs on the vehicle), needs a runtime dependency.
"""

from __future__ import annotations

import ast
import functools
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[2]
SKIP_DIRS = {"_generated", "build", "__pycache__", ".venv"}
_GUARDS = {"ImportError", "ModuleNotFoundError", "Exception", "BaseException"}

# Import name -> distribution, for names whose distribution is spelled differently or that are not
# installed where the test runs (importlib.metadata.packages_distributions() covers the rest).
IMPORT_TO_DIST = {
    "serial": "pyserial", "yaml": "pyyaml", "mavsdk_grpc": "mavsdk-grpc", "google": "protobuf",
    "grpc": "grpcio", "_pytest": "pytest", "mavfc": "mavfc", "sim": "mavfc-sim", "gcs_tools": "mavfc-gcs-tools",
    "mypyc": "mypy",  # a build requirement: in the build's isolated environment, not in the venv
}


@dataclass(frozen=True)
class Import:
    name: str       # top-level module name
    file: Path
    line: int
    optional: bool


def normalize(dist: str) -> str:
    return re.sub(r"[-_.]+", "-", dist).lower()


def requirement_name(req: str) -> str:
    """``"tomli>=1.1; python_version < '3.11'"`` -> ``"tomli"``."""
    m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", req)
    assert m, req
    return normalize(m.group(1))


def _guarded(handlers: list[ast.ExceptHandler]) -> bool:
    for h in handlers:
        if h.type is None:
            return True
        names = h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]
        if any(isinstance(n, ast.Name) and n.id in _GUARDS for n in names):
            return True
    return False


def _walk(node: ast.AST, optional: bool, out: list[tuple[str, int, bool]]) -> None:
    if isinstance(node, ast.Import):
        out.extend((a.name.split(".")[0], node.lineno, optional) for a in node.names)
    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
        out.append((node.module.split(".")[0], node.lineno, optional))
    elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "importorskip"
          and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
        out.append((node.args[0].value.split(".")[0], node.lineno, True))
    if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
        for child in node.orelse:  # the TYPE_CHECKING body never runs
            _walk(child, optional, out)
        return
    if isinstance(node, ast.Try):
        inner = optional or _guarded(node.handlers)
        for child in node.body:
            _walk(child, inner, out)
        for child in [*node.handlers, *node.orelse, *node.finalbody]:
            _walk(child, optional, out)
        return
    for child in ast.iter_child_nodes(node):
        _walk(child, optional, out)


def python_files(root: Path) -> Iterator[Path]:
    for f in sorted(root.rglob("*.py")):
        rel = f.relative_to(root).parts
        if not SKIP_DIRS.intersection(rel) and not any(p.endswith(".egg-info") for p in rel):
            yield f


def third_party_imports(root: Path, local: set[str]) -> list[Import]:
    """Every import under ``root`` that is neither the standard library nor in ``local``."""
    found: list[Import] = []
    for f in python_files(root):
        raw: list[tuple[str, int, bool]] = []
        _walk(ast.parse(f.read_text(encoding="utf-8"), str(f)), False, raw)
        found.extend(Import(n, f, line, opt) for n, line, opt in raw
                     if n not in sys.stdlib_module_names and n not in local and n != "__future__")
    return found


@functools.lru_cache(maxsize=1)
def _installed() -> dict[str, list[str]]:
    from importlib.metadata import packages_distributions

    return dict(packages_distributions())


def dist_of(import_name: str) -> str:
    """The distribution that provides ``import_name`` (assumed to share its name when unknown)."""
    if import_name in IMPORT_TO_DIST:
        return normalize(IMPORT_TO_DIST[import_name])
    dists = _installed().get(import_name)
    return normalize(dists[0]) if dists else normalize(import_name)


def pyproject(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))
