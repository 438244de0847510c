"""gcs_tools speaks MAVLink only: no import of mavfc or sim, statically (AST) and at run time."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FORBIDDEN = ("mavfc", "sim")


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names.append("." * node.level + (node.module or ""))
    return names


def test_no_module_imports_mavfc_or_sim() -> None:
    files = sorted((ROOT / "gcs_tools").rglob("*.py"))
    assert len(files) >= 8
    for path in files:
        for name in _imports(path):
            top = name.split(".")[0]
            assert top not in FORBIDDEN, f"{path.relative_to(ROOT)} imports {name}"
            assert not name.startswith(".."), f"{path.relative_to(ROOT)} reaches outside gcs_tools: {name}"


def test_the_cli_loads_without_mavfc_or_sim() -> None:
    code = ("import sys; from gcs_tools.__main__ import build_parser; build_parser(); "
            "import gcs_tools.pilot, gcs_tools.plan_files; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mavfc', 'sim')); "
            "assert not bad, bad; "
            "from gcs_tools.link import M, open_connection; assert M.__name__ == 'pymavlink.dialects.v20.common'; "
            "from pymavlink import mavutil; before = mavutil.mavlink.__name__; "
            "c = open_connection('udpin:127.0.0.1:0'); assert isinstance(c.mav, M.MAVLink); c.close(); "
            "assert mavutil.mavlink.__name__ == before, 'the process-wide dialect was switched'")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "gcs_tools", "--help"], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and "command" in r.stdout and "attitude" in r.stdout, r.stderr
