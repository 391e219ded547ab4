"""Redis and PostgreSQL stopped and started again under a working fleet.

Two server processes (`python -m fleet.server`) share a PostgreSQL cluster and a
Redis of this test's own (initdb/pg_ctl and redis-server on free ports: the
machine's services are never touched). Three agent processes report to them, the
tractor driving its rows, and a farmer's Chromium shows the live map from the
other process. Then one service goes away for a while and comes back:

- the map moves again by itself (its websocket reconnects, the farm feed joins
  its Redis group again), with no reload;
- every sample every agent made is in the database exactly once (the agents keep
  what was refused and send it again).

Skips when initdb, pg_ctl, redis-server or Chromium are missing, unless
FLEET_REQUIRE_SERVICES=1 (CI), where that is a failure.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

from tests.integration.conftest import (
    PYTHON,
    REPO,
    AgentProcess,
    free_tcp_port,
    server_command,
    wait_until,
)

pytestmark = [pytest.mark.integration, pytest.mark.services]

CHROMIUM = Path("/usr/bin/chromium")
AWAY_S = 30.0  # a deadline for "the agents noticed", never a measurement
RECOVER_S = 90.0


def missing(what: str) -> None:
    message = f"{what} is not installed; the fault tests need it"
    if os.environ.get("FLEET_REQUIRE_SERVICES") == "1":
        pytest.fail(f"FLEET_REQUIRE_SERVICES=1 but {message}")
    pytest.skip(message)


def tool(name: str) -> str:
    found = shutil.which(name)
    if found is None:
        missing(name)
    return str(found)


# --- the services of the test's own ---------------------------------------------------


class Postgres:
    """A throwaway cluster: initdb in a temporary directory, pg_ctl to stop and start it."""

    def __init__(self) -> None:
        self.initdb, self.pg_ctl = tool("initdb"), tool("pg_ctl")
        self.root = Path(tempfile.mkdtemp(prefix="fleet-fault-pg-"))
        self.data = self.root / "data"
        self.port = free_tcp_port()
        if os.geteuid() == 0:  # PostgreSQL refuses to run as root
            shutil.chown(self.root, "postgres", "postgres")
        self.url = f"postgres://postgres@127.0.0.1:{self.port}/fleet"

    def _run(self, *argv: str) -> None:
        command = ["runuser", "-u", "postgres", "--", *argv] if os.geteuid() == 0 else list(argv)
        subprocess.run(command, check=True, capture_output=True, timeout=120)

    def create(self) -> None:
        self._run(self.initdb, "-D", str(self.data), "-U", "postgres", "-A", "trust", "--no-sync")
        self.start()
        import psycopg

        with psycopg.connect(self.url.replace("/fleet", "/postgres"), autocommit=True) as admin:
            admin.execute("CREATE DATABASE fleet")

    def start(self) -> None:
        options = f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.root}"
        log = str(self.root / "postgres.log")
        self._run(self.pg_ctl, "-D", str(self.data), "-l", log, "-o", options, "-w", "start")

    def stop(self) -> None:
        self._run(self.pg_ctl, "-D", str(self.data), "-m", "fast", "-w", "stop")

    def sql(self, query: str, *params) -> list[tuple]:
        import psycopg

        with psycopg.connect(self.url, connect_timeout=5) as connection:
            return connection.execute(query, params).fetchall()

    def discard(self) -> None:
        try:
            self.stop()
        except subprocess.CalledProcessError:
            pass  # already stopped
        shutil.rmtree(self.root, ignore_errors=True)


class Redis:
    """A throwaway redis-server with nothing kept on disk: a restart forgets every key."""

    def __init__(self, workdir: Path) -> None:
        self.binary = tool("redis-server")
        self.workdir, self.port = workdir, free_tcp_port()
        self.process: subprocess.Popen[bytes] | None = None
        self.url = f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        log = (self.workdir / "redis.log").open("ab")
        self.process = subprocess.Popen(
            [self.binary, "--port", str(self.port), "--bind", "127.0.0.1", "--save", ""]
            + ["--appendonly", "no", "--dir", str(self.workdir)],
            stdout=log,
            stderr=log,
        )
        import redis

        client = redis.Redis.from_url(self.url, socket_connect_timeout=1)

        def answers() -> bool:
            try:
                return bool(client.ping())
            except redis.RedisError:
                return False

        wait_until(answers, 30, "the test's redis-server")
        client.close()

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            self.process.wait(timeout=30)


# --- the fleet on them ---------------------------------------------------------------------


class Fleet:
    def __init__(self, workdir: Path, postgres: Postgres, redis: Redis) -> None:
        self.workdir, self.postgres, self.redis = workdir, postgres, redis
        self.env = {
            **os.environ,
            "DATABASE_URL": postgres.url,
            "REDIS_URL": redis.url,
            "FLEET_PROFILE": "dev",
            "FLEET_VAR_DIR": str(workdir),
            "CELERY_QUEUE": f"fleet-fault-{os.getpid()}",
            "LOG_LEVEL": "WARNING",
            "PYTHONUNBUFFERED": "1",
            # No map tiles: a closed local port fails at once, as a field with no network.
            "MAP_STREET_TILES": "http://127.0.0.1:9/{z}/{x}/{y}.png",
            "MAP_AERIAL_TILES": "http://127.0.0.1:9/a/{z}/{x}/{y}.png",
        }
        self.env.pop("DJANGO_SETTINGS_MODULE", None)
        self.servers: list[tuple[int, subprocess.Popen[bytes]]] = []
        self.keys: dict[str, str] = {}

    def manage(self, *args: str) -> None:
        done = subprocess.run(
            [PYTHON, "manage.py", *args],
            cwd=REPO,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert done.returncode == 0, done.stderr[-3000:]

    def start(self) -> None:
        self.manage("migrate", "--noinput", "-v0")
        self.manage("seed_demo", "--keys-file", str(self.workdir / "keys.json"))
        self.keys = json.loads((self.workdir / "keys.json").read_text())
        for _ in range(2):
            port = free_tcp_port()
            log = (self.workdir / f"server-{port}.log").open("wb")
            process = subprocess.Popen(
                server_command(port), cwd=REPO, env=self.env, stdout=log, stderr=log
            )
            self.servers.append((port, process))
        for port, _ in self.servers:
            wait_until(lambda port=port: self.answers(port), 60, f"the server on {port}")

    def url(self, n: int) -> str:
        return f"http://127.0.0.1:{self.servers[n][0]}"

    @staticmethod
    def answers(port: int) -> bool:
        try:
            return httpx.get(f"http://127.0.0.1:{port}/login/", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    def stop(self) -> None:
        for _, process in self.servers:
            process.terminate()
        for _, process in self.servers:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()

    def logs(self) -> str:
        return "\n".join(
            f"--- {log.name}\n{log.read_text(errors='replace')[-2000:]}"
            for log in sorted(self.workdir.glob("server-*.log"))
        )


@pytest.fixture(scope="module")
def fleet(tmp_path_factory) -> Iterator[Fleet]:
    workdir = tmp_path_factory.mktemp("faults")
    postgres = Postgres()
    redis = Redis(workdir)
    fleet = Fleet(workdir, postgres, redis)
    try:
        postgres.create()
        redis.start()
        fleet.start()
        yield fleet
    finally:
        fleet.stop()
        redis.stop()
        postgres.discard()


# --- the farmer's browser -------------------------------------------------------------------


class Browser:
    """A farmer's Chromium on the live map, driven from a thread of its own (the browser
    tests of the same session keep Playwright's event loop in the main thread)."""

    def __init__(self, url: str) -> None:
        if not CHROMIUM.exists():
            missing(str(CHROMIUM))
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self.url = url
        self.call(self._open)

    def call(self, function: Callable, *args):
        return self.pool.submit(function, *args).result(timeout=120)

    def _open(self) -> None:
        from playwright.sync_api import sync_playwright

        from tests.browser.conftest import CHROMIUM_ARGS

        self.playwright = sync_playwright().start()
        self.browser = self.playwright.chromium.launch(
            executable_path=str(CHROMIUM), args=CHROMIUM_ARGS
        )
        self.page = self.browser.new_page()
        self.page.set_default_timeout(30_000)
        self.page.goto(self.url + "/login/")
        self.page.get_by_label("User name").fill("farmer")
        self.page.get_by_label("Password").fill("apelsvoll")
        self.page.get_by_role("button", name="Log in").click()
        self.page.wait_for_url(lambda address: "/farms/apelsvoll/" in address)

    def _tractor_lon(self) -> str | None:
        marker = self.page.locator('.vehicle[data-name="Arvaker"]')
        return marker.get_attribute("data-lon") if marker.count() else None

    def tractor_lon(self) -> str | None:
        return self.call(self._tractor_lon)

    def link(self) -> str | None:
        return self.call(lambda: self.page.locator("#link-dot").get_attribute("data-state"))

    def close(self) -> None:
        def shut() -> None:
            self.browser.close()
            self.playwright.stop()

        self.call(shut)
        self.pool.shutdown()


def the_map_moves(browser: Browser, what: str, steps: int = 3) -> None:
    """The tractor's marker takes `steps` new positions: the live map is live."""
    seen = [browser.tractor_lon()]

    def moved() -> bool:
        lon = browser.tractor_lon()
        if lon is not None and lon != seen[-1]:
            seen.append(lon)
        return len(seen) > steps

    wait_until(moved, RECOVER_S, f"the map to move {what} (link: {browser.link()})", 0.1)


# --- the agents, and what they made ------------------------------------------------------------


def start_agents(fleet: Fleet, workdir: Path) -> list[AgentProcess]:
    """The tractor and the station report to the first server, the robot to the second."""
    return [
        AgentProcess(workdir, fleet.url(0), fleet.keys["Arvaker"], "tractor", "Arvaker"),
        AgentProcess(workdir, fleet.url(1), fleet.keys["Alsvinn"], "robot", "Alsvinn"),
        AgentProcess(workdir, fleet.url(0), fleet.keys["ACS"], "charger", "ACS"),
    ]


def posts_failed(agents: list[AgentProcess]) -> int:
    return sum(agent.stats().get("posts_failed", 0) for agent in agents)


def nothing_lost(fleet: Fleet, agents: list[AgentProcess]) -> str:
    """Every sample each agent made is stored once; the agents are stopped first."""
    wait_until(
        lambda: all(a.stats().get("buffered", 1) == 0 for a in agents),
        RECOVER_S,
        "the agents to send what they kept",
    )
    summary = []
    for agent in agents:
        assert agent.stop() == 0, agent.log_tail()
        stats = agent.stats()
        assert stats["buffered"] == 0, agent.log_tail()
        rows = fleet.postgres.sql(
            "SELECT seq FROM vehicles_telemetrysample WHERE boot_id = %s ORDER BY seq",
            stats["boot_id"],
        )
        assert [seq for (seq,) in rows] == list(range(stats["produced"])), agent.log_tail()
        summary.append(f"{agent.stats_path.stem}: {stats['produced']} stored once")
    return "; ".join(summary)


@pytest.fixture
def agents(fleet, tmp_path) -> Iterator[list[AgentProcess]]:
    started = start_agents(fleet, tmp_path)
    yield started
    for agent in started:
        agent.stop()


@pytest.fixture
def browser(fleet) -> Iterator[Browser]:
    browser = Browser(fleet.url(1))
    yield browser
    browser.close()


# --- what must hold ------------------------------------------------------------------------------


def test_redis_stopped_and_started_again_the_map_recovers_and_nothing_is_lost(
    fleet, agents, browser
):
    the_map_moves(browser, "before the fault")
    failed_before = posts_failed(agents)
    fleet.redis.stop()
    stopped = time.monotonic()
    # Away while the agents go on: the tractor reports at 5 Hz, so a few seconds of it.
    wait_until(
        lambda: time.monotonic() - stopped > 5 and all(a.alive() for a in agents),
        AWAY_S,
        "the agents running while Redis is away",
    )
    fleet.redis.start()  # empty: every group, cache entry and queued job is gone
    restarted = time.monotonic()
    the_map_moves(browser, f"after Redis came back\n{fleet.logs()}")
    recovered_s = time.monotonic() - restarted
    summary = nothing_lost(fleet, agents)
    print(
        f"\nRedis away {restarted - stopped:.1f} s; the map moved again "
        f"{recovered_s:.1f} s after it came back; failed posts during the fault "
        f"{posts_failed(agents) - failed_before}; {summary}"
    )


def test_postgres_restarted_the_map_recovers_and_nothing_is_lost(fleet, agents, browser):
    the_map_moves(browser, "before the fault")
    failed_before = posts_failed(agents)
    fleet.postgres.stop()
    stopped = time.monotonic()
    wait_until(
        lambda: time.monotonic() - stopped > 5 and posts_failed(agents) > failed_before,
        AWAY_S,
        "the agents to find the database gone",
    )
    fleet.postgres.start()
    restarted = time.monotonic()
    the_map_moves(browser, f"after PostgreSQL came back\n{fleet.logs()}")
    recovered_s = time.monotonic() - restarted
    summary = nothing_lost(fleet, agents)
    print(
        f"\nPostgreSQL away {restarted - stopped:.1f} s; the map moved again "
        f"{recovered_s:.1f} s after it came back; failed posts during the fault "
        f"{posts_failed(agents) - failed_before}; {summary}"
    )
