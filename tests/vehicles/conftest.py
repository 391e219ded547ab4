"""Fixtures of the rules and liveness tests: a fixed clock and the in-memory layer."""

from datetime import UTC, datetime

import pytest
import time_machine
from channels.layers import get_channel_layer

START = datetime(2026, 12, 13, 11, 0, 0, tzinfo=UTC)


@pytest.fixture
def layer(settings):
    """The in-memory channel layer, whatever the suite runs on: these tests are about what
    the rules send; the real Redis path is the service tests' (tests/integration)."""
    settings.CHANNEL_LAYERS = {"default": {"BACKEND": "channels.layers.InMemoryChannelLayer"}}
    return get_channel_layer()


@pytest.fixture
def clock():
    with time_machine.travel(START, tick=False) as traveller:
        yield traveller
