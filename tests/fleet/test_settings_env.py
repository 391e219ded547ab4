"""Settings read the environment; a bad value stops start-up naming the variable."""

import os
import subprocess
import sys

import pytest

from fleet.env import BadSetting, env_bool, env_float, env_url


def start(**env) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if k not in {"FLEET_PROFILE", "SECRET_KEY"}}
    return subprocess.run(
        [
            sys.executable,
            "-c",
            "import django; from django.conf import "
            "settings; settings.INSTALLED_APPS; print(settings.OFFLINE_AFTER)",
        ],
        env=full | {"DJANGO_SETTINGS_MODULE": "fleet.settings"} | env,
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize(
    "name, value",
    [
        ("OFFLINE_AFTER", "soon"),
        ("OFFLINE_COMMAND_WAIT", "a minute"),
        ("OFFLINE_COMMAND_WAIT", "0"),
        ("DEBUG", "maybe"),
        ("DATABASE_URL", "mysql2://x"),
        ("REDIS_URL", "localhost:6379"),
    ],
)
def test_a_bad_value_names_the_variable(name, value):
    result = start(FLEET_PROFILE="dev", **{name: value})
    assert result.returncode != 0
    assert name in result.stderr


def test_production_needs_a_secret_key():
    result = start()
    assert result.returncode != 0 and "SECRET_KEY is required" in result.stderr
    ok = start(SECRET_KEY="x" * 50, OFFLINE_AFTER="7.5")
    assert ok.returncode == 0 and ok.stdout.strip() == "7.5"


def test_the_helpers(monkeypatch):
    monkeypatch.setenv("X_BOOL", "yes")
    monkeypatch.setenv("X_NUM", "-1")
    assert env_bool("X_BOOL", False) is True
    with pytest.raises(BadSetting, match="X_NUM"):
        env_float("X_NUM", 1.0, minimum=0)
    assert env_url("X_UNSET", ("redis",)) is None
