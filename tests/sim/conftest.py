"""Make the repository root importable (``sim`` and ``mavfc``) when pytest is run from anywhere,
without installing the package: tests/sim has no ``__init__.py`` (so ``tests/sim`` can never
shadow the top-level ``sim`` package), which means pytest only puts this folder on sys.path."""

from __future__ import annotations

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
