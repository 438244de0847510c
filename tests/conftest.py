"""Markers by location, so the fast tests and the end-to-end tests can be selected separately
without each test file having to remember its marker (the markers are registered in pyproject.toml):

- ``e2e``: whole-system runs -- a real ``mavfc sil`` driven by MAVSDK / pymavlink (``tests/e2e``),
  closed-loop SIL flights of the full stack (``tests/sitl``) and the fresh-venv install
  (``tests/packaging/test_fresh_install.py``, which also carries ``packaging``);
- ``slow``: each test takes seconds of wall time (every ``e2e`` test, plus the real-time MAVSDK
  clients in ``tests/mavlink/test_mavsdk.py``).

``python -m pytest -m "not e2e"`` is the fast set; ``-m e2e`` the rest. A file elsewhere that flies
the whole stack marks itself with ``pytestmark = [pytest.mark.e2e, pytest.mark.slow]``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

_TESTS = Path(__file__).resolve().parent
_E2E_DIRS = ("e2e", "sitl")
_SLOW_FILES = ("mavlink/test_mavsdk.py",)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        try:
            rel = Path(item.path).resolve().relative_to(_TESTS)
        except ValueError:
            continue
        if rel.parts[0] in _E2E_DIRS:
            item.add_marker(pytest.mark.e2e)
            item.add_marker(pytest.mark.slow)
        elif rel.as_posix() in _SLOW_FILES:
            item.add_marker(pytest.mark.slow)
