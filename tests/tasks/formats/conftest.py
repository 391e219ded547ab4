from pathlib import Path

import pytest

FILES = Path(__file__).resolve().parent.parent / "files"


@pytest.fixture
def file_bytes():
    """The bytes of a fixture file in tests/tasks/files/, as a tool wrote it."""
    return lambda name: (FILES / name).read_bytes()
