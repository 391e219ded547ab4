"""Settings read the environment; a bad value stops start-up naming the variable."""

import os
import secrets
import subprocess
import sys
from pathlib import Path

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


STRONG = secrets.token_urlsafe(50)
REPO = Path(__file__).resolve().parents[2]


def test_production_needs_a_secret_key():
    result = start()
    assert result.returncode != 0 and "SECRET_KEY is required" in result.stderr
    ok = start(SECRET_KEY=STRONG, OFFLINE_AFTER="7.5")
    assert ok.returncode == 0 and ok.stdout.strip() == "7.5"


@pytest.mark.parametrize(
    "key",
    [
        "x",
        "short-but-random-Qm3v9",
        "x" * 60,
        "change-me-to-50-random-characters",
        "django-insecure-" + secrets.token_urlsafe(50),
    ],
    ids=[
        "one-letter",
        "short",
        "one-character-repeated",
        "the-example-placeholder",
        "django-insecure",
    ],
)
def test_production_refuses_a_short_or_known_weak_secret_key(key):
    result = start(SECRET_KEY=key)
    assert result.returncode != 0
    assert "BadSetting: SECRET_KEY is" in result.stderr
    assert "secrets.token_urlsafe(50)" in result.stderr  # and how to make a good one


def test_production_refuses_debug_naming_it():
    result = start(SECRET_KEY=STRONG, DEBUG="1")
    assert result.returncode != 0 and "BadSetting: DEBUG is refused in production" in result.stderr
    # The relaxed profiles may debug.
    assert start(FLEET_PROFILE="dev", DEBUG="1").returncode == 0


def check_deploy(**env) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if k not in {"FLEET_PROFILE", "DEBUG"}}
    production = {"SECRET_KEY": STRONG, "ALLOWED_HOSTS": "fleet.example.org"}
    return subprocess.run(
        [sys.executable, "manage.py", "check", "--deploy", "--fail-level", "WARNING"],
        cwd=REPO,
        env=full | {"DJANGO_SETTINGS_MODULE": "fleet.settings"} | production | env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_check_deploy_is_clean_behind_the_tls_proxy():
    result = check_deploy(BEHIND_TLS_PROXY="1")
    assert result.returncode == 0, result.stderr
    assert "no issues" in result.stdout


def test_check_deploy_says_what_turning_off_hsts_and_the_redirect_costs():
    result = check_deploy(BEHIND_TLS_PROXY="1", SECURE_HSTS_SECONDS="0", SECURE_SSL_REDIRECT="0")
    assert result.returncode != 0
    assert "security.W004" in result.stderr and "security.W008" in result.stderr


def test_the_helpers(monkeypatch):
    monkeypatch.setenv("X_BOOL", "yes")
    monkeypatch.setenv("X_NUM", "-1")
    assert env_bool("X_BOOL", False) is True
    with pytest.raises(BadSetting, match="X_NUM"):
        env_float("X_NUM", 1.0, minimum=0)
    assert env_url("X_UNSET", ("redis",)) is None


def test_the_embedded_database_is_on_disk_before_a_report_is_answered(tmp_path):
    """An agent deletes the samples the server acknowledged: with SQLite's NORMAL a
    power cut of the farm's PC lost the last of them, so every commit is flushed (FULL)."""
    code = (
        "import django; django.setup(); from django.db import connection; "
        "c = connection.cursor(); "
        "print(c.execute('PRAGMA synchronous').fetchone()[0], "
        "c.execute('PRAGMA journal_mode').fetchone()[0])"
    )
    full = {k: v for k, v in os.environ.items() if k not in {"FLEET_PROFILE", "SECRET_KEY"}}
    env = full | {
        "DJANGO_SETTINGS_MODULE": "fleet.settings",
        "DATABASE_URL": f"sqlite:///{tmp_path / 'fleet.sqlite3'}",
        "FLEET_PROFILE": "production",
        "SECRET_KEY": secrets.token_urlsafe(50),
    }
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["2", "wal"]  # 2 is FULL
