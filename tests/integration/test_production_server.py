"""One production server process with no proxy of its own is a working deployment.

`python -m fleet.server` in the production profile behind the TLS proxy's headers:
static files from collectstatic under hashed names, compressed and cached for a
year (WhiteNoise); HSTS and secure cookies over HTTPS; plain HTTP sent on to HTTPS.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import subprocess
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from tests.integration.conftest import PYTHON, REPO, free_tcp_port, server_command, wait_until

pytestmark = pytest.mark.integration

HTTPS = {"X-Forwarded-Proto": "https"}


def production_env(var: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in {"DEBUG", "REDIS_URL"}}
    env.pop("DJANGO_SETTINGS_MODULE", None)
    return env | {
        "FLEET_PROFILE": "production",
        "SECRET_KEY": secrets.token_urlsafe(50),
        "ALLOWED_HOSTS": "127.0.0.1",
        "BEHIND_TLS_PROXY": "1",
        "FLEET_VAR_DIR": str(var),
        "DATABASE_URL": f"sqlite:///{var / 'db.sqlite3'}",
    }


@dataclass
class Production:
    url: str
    static: Path  # what collectstatic wrote

    def get(self, path: str, **headers: str) -> httpx.Response:
        return httpx.get(self.url + path, headers=HTTPS | headers)


@pytest.fixture(scope="module")
def production(tmp_path_factory):
    var = tmp_path_factory.mktemp("production")
    env = production_env(var)
    subprocess.run(
        [PYTHON, "manage.py", "collectstatic", "--noinput", "-v0"],
        cwd=REPO,
        env=env,
        check=True,
        timeout=300,
    )
    port = free_tcp_port()
    log = (var / "server.log").open("wb")
    server = subprocess.Popen(server_command(port), cwd=REPO, env=env, stdout=log, stderr=log)
    url = f"http://127.0.0.1:{port}"

    def answers() -> bool:
        try:
            return httpx.get(url + "/login/", headers=HTTPS, timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        wait_until(answers, 60, "the production server")
        yield Production(url, var / "static")
    finally:
        server.terminate()
        server.wait(timeout=20)


def test_over_https_the_login_page_has_hsts_and_secure_cookies(production):
    page = production.get("/login/")
    assert page.status_code == 200
    assert page.headers["strict-transport-security"] == (
        "max-age=31536000; includeSubDomains; preload"
    )
    assert "secure" in page.headers["set-cookie"].lower()


def test_plain_http_is_sent_on_to_https(production):
    answer = httpx.get(production.url + "/login/")
    assert answer.status_code == 301
    assert answer.headers["location"].startswith("https://")


def test_static_files_come_hashed_compressed_and_cached_for_a_year(production):
    page = production.get("/login/").text
    css = re.search(r'href="(/static/css/fleet\.[0-9a-f]{12}\.css)"', page)
    assert css, "the page names the stylesheet by its hashed name"
    answer = production.get(css.group(1), **{"Accept-Encoding": "gzip"})
    assert answer.status_code == 200
    assert answer.headers["content-encoding"] == "gzip"
    assert "max-age=315360000" in answer.headers["cache-control"]
    assert "immutable" in answer.headers["cache-control"]
    assert b".login" in answer.content  # httpx took the gzip off: the stylesheet itself


def test_the_map_s_modules_import_each_other_by_hashed_name(production):
    # After an upgrade a browser never mixes an old module with a new one.
    manifest = json.loads((production.static / "staticfiles.json").read_text())["paths"]
    entry = production.get("/static/" + manifest["js/dashboard.js"])
    assert entry.status_code == 200
    assert re.search(rb'from "\./api\.[0-9a-f]{12}\.js"', entry.content)


def test_several_workers_are_refused_without_redis(tmp_path):
    env = production_env(tmp_path) | {"FLEET_PROFILE": "dev"}
    result = subprocess.run(
        [PYTHON, "-m", "fleet.server", "--workers", "2"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "--workers 2 needs REDIS_URL" in result.stderr
