"""Fixtures for the MAVLink tests (the harness itself is in mavlink_harness.py)."""

from __future__ import annotations

from typing import Any

import pytest
from mavlink_harness import Gcs, Vehicle


@pytest.fixture
def vehicle() -> Any:
    v = Vehicle()
    yield v
    v.close()


@pytest.fixture
def gcs(vehicle: Vehicle) -> Any:
    g = Gcs(vehicle.port)
    g.heartbeat()
    vehicle.step()
    yield g
    g.close()
