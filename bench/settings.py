"""The project's settings with the bench's URLconf (the project's URLs plus a trivial view)."""

from fleet.settings import *  # noqa: F403

ROOT_URLCONF = "bench.urls"
