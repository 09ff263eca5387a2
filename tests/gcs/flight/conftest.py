"""The distributed flights several test modules read: each flown once per test session."""

from __future__ import annotations

import pytest

from tests.gcs.flight.distributed_kit import fly_three_distributed


@pytest.fixture(scope="session")
def distributed_flight(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """l0, l1 and f1_1, an agent process each."""
    return fly_three_distributed(tmp_path_factory.mktemp("distributed"))


@pytest.fixture(scope="session")
def grouped_flight(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """The same, l0 and l1 in one agent process, f1_1 in another."""
    return fly_three_distributed(tmp_path_factory.mktemp("grouped"), "--aircraft-per-agent", "2")
