from collections.abc import Iterator

import pytest

from tests.agents.fake_server import FakeFleetServer


@pytest.fixture
def fake_server() -> Iterator[FakeFleetServer]:
    server = FakeFleetServer().start()
    yield server
    server.go_away()
