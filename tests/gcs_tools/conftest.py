"""Fixtures for the gcs_tools tests: one ``mavfc sil`` per test module (started as tests/e2e does,
on free UDP ports), and the URL a tool listens on to reach it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.e2e.conftest import Vehicle, free_udp_port


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "e2e: starts a real mavfc sil (slower)")


@pytest.fixture(scope="module")
def sil(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Vehicle]:
    v = Vehicle(tmp_path_factory.mktemp("sil") / "state", free_udp_port())
    yield v
    v.stop()
    assert not v.errors, v.errors


@pytest.fixture(scope="module")
def url(sil: Vehicle) -> str:
    return f"udpin:127.0.0.1:{sil.client_port}"
