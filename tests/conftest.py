"""Fixtures shared by scanray's test suites (plain helpers are in helpers.py)."""
from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from device_helpers import FakeDevice
from helpers import SIM, require_file


@pytest.fixture(scope="session")
def sim() -> Path:
    """The simulator binary, built by `make`."""
    return require_file(SIM, "run `make` first")


@pytest.fixture
def fake() -> Iterator[Callable[..., FakeDevice]]:
    """make(handler) starts a FakeDevice answering with handler; all are
    closed when the test ends."""
    made: list[FakeDevice] = []

    def make(handler: Callable[[int, int, bytes], list[tuple[int, bytes]]]) -> FakeDevice:
        d = FakeDevice(handler)
        made.append(d)
        return d

    yield make
    for d in made:
        d.close()
