"""``python -m gcs_tools.pilot`` (the README's old name) forwards to ``command``, keeping its units."""

from __future__ import annotations

import pytest


def test_pilot_alias_translates_the_old_rates_units(monkeypatch: pytest.MonkeyPatch) -> None:
    import gcs_tools.__main__ as cli
    from gcs_tools.pilot import main as pilot

    seen: list[list[str]] = []
    monkeypatch.setattr(cli, "main", lambda argv: seen.append(argv) or 0)
    pilot(["--url", "udpin:0.0.0.0:14551", "rates", "0.05", "0", "-0.1", "0.62", "2"])
    pilot(["goto", "2", "2", "-3"])
    assert seen == [["command", "--url", "udpin:0.0.0.0:14551", "rates", "2.86479", "0", "-5.72958", "0.62",
                     "--duration", "2"], ["command", "goto", "2", "2", "-3"]]
