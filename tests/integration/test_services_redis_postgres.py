"""Several server processes on the real PostgreSQL and Redis (127.0.0.1), as in production.

Two server processes (`python -m fleet.server`) share a fresh PostgreSQL database
and Redis; a Celery worker and Celery beat run beside them. Shown here: an agent
report posted to one server reaches a browser's websocket on the other; the
worker takes a job from Redis and its result lands in the database; beat drives
the liveness sweep, so a silent vehicle becomes offline with exactly one Event.

Skips when PostgreSQL or Redis is not answering, unless FLEET_REQUIRE_SERVICES=1
(CI sets it when both are up), where a missing service fails the test instead.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import httpx
import pytest

from tests import waiting
from tests.integration.conftest import server_command

pytestmark = [pytest.mark.integration, pytest.mark.services]

REPO = Path(__file__).resolve().parents[2]
PYTHON = sys.executable
CELERY = str(Path(PYTHON).with_name("celery"))
PG_HOST, PG_PORT, REDIS_HOST, REDIS_PORT = "127.0.0.1", 5432, "127.0.0.1", 6379
OFFLINE_AFTER_S = 1.0
WAIT_S = 30.0  # a deadline against hanging, never a measurement


def unavailable(what: str, problem: Exception) -> None:
    message = (
        f"{what} on 127.0.0.1 does not answer ({str(problem).strip()}); "
        "start it to run the service tests"
    )
    if os.environ.get("FLEET_REQUIRE_SERVICES") == "1":
        pytest.fail(f"FLEET_REQUIRE_SERVICES=1 but {message}")
    pytest.skip(message)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def wait_until(check: Callable[[], object], what: str, timeout_s: float = WAIT_S):
    return waiting.wait_until(check, timeout_s, what, every_s=0.2)


# --- the services ------------------------------------------------------------------


@pytest.fixture(scope="module")
def postgres() -> Iterator[str]:
    psycopg = pytest.importorskip("psycopg")
    try:
        admin = psycopg.connect(
            host=PG_HOST,
            port=PG_PORT,
            user="postgres",
            dbname="postgres",
            autocommit=True,
            connect_timeout=3,
        )
    except psycopg.OperationalError as problem:
        unavailable("PostgreSQL", problem)
    name = f"fleet_it_{secrets.token_hex(4)}"
    admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgres://postgres@{PG_HOST}:{PG_PORT}/{name}"
    finally:
        admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        admin.close()


@pytest.fixture(scope="module")
def redis_url() -> Iterator[str]:
    redis = pytest.importorskip("redis")
    # A database number of its own, so the suite never meets a running deployment's keys.
    url = f"redis://{REDIS_HOST}:{REDIS_PORT}/{secrets.choice(range(8, 16))}"
    client = redis.Redis.from_url(url, socket_connect_timeout=3)
    try:
        client.ping()
    except redis.RedisError as problem:
        unavailable("Redis", problem)
    yield url
    client.close()


@dataclass
class Stack:
    env: dict[str, str]
    workdir: Path
    database_url: str
    redis_url: str
    queue: str
    keys: dict[str, str] = field(default_factory=dict)
    ports: list[int] = field(default_factory=list)
    processes: list[tuple[subprocess.Popen, Path]] = field(default_factory=list)

    def start(self, name: str, *argv: str) -> Path:
        log = self.workdir / f"{name}.log"
        process = subprocess.Popen(
            argv,
            cwd=REPO,
            env=self.env,
            stdout=log.open("wb"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.processes.append((process, log))
        return log

    def server(self) -> int:
        port = free_port()
        self.start(f"server-{port}", *server_command(port))
        self.ports.append(port)
        return port

    def stop(self) -> None:
        for process, _ in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process, _ in self.processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()

    def wait_until(self, check: Callable[[], object], what: str):
        """wait_until, telling what the processes said if it gives up."""
        try:
            return wait_until(check, what)
        except AssertionError as problem:
            raise AssertionError(f"{problem}\n{self.logs()}") from None

    def logs(self) -> str:
        return "\n".join(
            f"--- {log.name}\n{log.read_text(errors='replace')[-2000:]}"
            for _, log in self.processes
        )

    def sql(self, query: str, *params) -> list[tuple]:
        import psycopg

        with psycopg.connect(self.database_url) as connection:
            return connection.execute(query, params).fetchall()


def manage(env: dict[str, str], *args: str) -> None:
    result = subprocess.run(
        [PYTHON, "manage.py", *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, f"manage.py {args[0]}: {result.stderr[-3000:]}"


def answers(port: int) -> bool:
    try:
        return httpx.get(f"http://127.0.0.1:{port}/login/", timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


@pytest.fixture(scope="module")
def stack(postgres, redis_url, tmp_path_factory) -> Iterator[Stack]:
    workdir = tmp_path_factory.mktemp("services")
    queue = f"fleet-it-{uuid.uuid4().hex[:8]}"
    env = {
        **os.environ,
        "DATABASE_URL": postgres,
        "REDIS_URL": redis_url,
        "FLEET_PROFILE": "dev",
        "FLEET_VAR_DIR": str(workdir),
        "CELERY_QUEUE": queue,
        "OFFLINE_AFTER": str(OFFLINE_AFTER_S),
        "LIVENESS_SWEEP_INTERVAL": "0.5",
        "LOG_LEVEL": "WARNING",
        "PYTHONUNBUFFERED": "1",
    }
    env.pop("DJANGO_SETTINGS_MODULE", None)
    stack = Stack(env, workdir, postgres, redis_url, queue)
    manage(env, "migrate", "--noinput", "-v0")
    manage(env, "seed_demo", "--keys-file", str(workdir / "keys.json"))
    stack.keys = json.loads((workdir / "keys.json").read_text())
    try:
        for _ in range(2):
            stack.server()
        stack.start(
            "worker",
            CELERY,
            "-A",
            "fleet",
            "worker",
            "--pool=solo",
            "--loglevel=INFO",
            "-Q",
            f"{queue},{queue}.heavy",
            "--without-heartbeat",
            "--without-gossip",
            "--without-mingle",
        )
        stack.start(
            "beat",
            CELERY,
            "-A",
            "fleet",
            "beat",
            "--loglevel=INFO",
            "--schedule",
            str(workdir / "beat"),
        )
        for port in stack.ports:
            stack.wait_until(lambda port=port: answers(port), f"the server on port {port}")
        yield stack
    finally:
        stack.stop()
        _forget_queues(redis_url, queue)


def _forget_queues(url: str, queue: str) -> None:
    import redis

    client = redis.Redis.from_url(url)
    for key in client.scan_iter(f"*{queue}*"):
        client.delete(key)
    client.close()


# --- an agent and a browser ---------------------------------------------------------------


def report(port: int, key: str, **sample) -> dict:
    now = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    body = {
        "boot_id": secrets.token_hex(8),
        "samples": [
            {
                "seq": 1,
                "t": now,
                "lat": 60.8707,
                "lon": 10.6108,
                "heading": 0.0,
                "speed": 0.0,
                "battery": 80.0,
                "state": "idle",
            }
            | sample
        ],
    }
    answer = httpx.post(
        f"http://127.0.0.1:{port}/api/agent/v1/report",
        json=body,
        headers={"Authorization": f"Bearer {key}"},
        timeout=10,
    )
    assert answer.status_code == 200, answer.text
    return answer.json()


def log_in(browser: httpx.Client) -> None:
    """Log in as the demo farmer the way a browser does: the form, its CSRF token, POST."""
    form = browser.get("/login/")
    token = form.text.split('name="csrfmiddlewaretoken" value="', 1)[1].split('"', 1)[0]
    answer = browser.post(
        "/login/",
        data={"username": "farmer", "password": "apelsvoll", "csrfmiddlewaretoken": token},
    )
    assert answer.status_code == 302, answer.text[-500:]


def session_cookie(port: int) -> str:
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as browser:
        log_in(browser)
        return browser.cookies["sessionid"]


async def live_messages(
    port: int, cookie: str, until: Callable[[dict], bool], then: Callable[[], object] | None = None
) -> list[dict]:
    """Open the farm's live websocket, call `then()`, collect messages until one matches."""
    from websockets.asyncio.client import connect

    url = f"ws://127.0.0.1:{port}/ws/farms/apelsvoll/live/"
    seen: list[dict] = []
    async with connect(
        url, origin=f"http://127.0.0.1:{port}", additional_headers={"Cookie": f"sessionid={cookie}"}
    ) as socket_:
        seen.append(json.loads(await asyncio.wait_for(socket_.recv(), WAIT_S)))
        if then is not None:
            await asyncio.to_thread(then)
        async with asyncio.timeout(WAIT_S):
            while not until(seen[-1]):
                frame = json.loads(await socket_.recv())
                # The live feed sends what changed in batches; look at each message.
                for message in frame["messages"] if frame["type"] == "batch" else [frame]:
                    seen.append(message)
                    if until(message):
                        break
    return seen


def run_in_own_loop(coroutine):
    """asyncio.run in a thread of its own: the browser tests' Playwright keeps an event
    loop running in the main thread for the whole session."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(asyncio.run, coroutine).result()


def vehicle_id(stack: Stack, name: str) -> int:
    return stack.sql("SELECT id FROM vehicles_vehicle WHERE name = %s", name)[0][0]


# --- what must hold -------------------------------------------------------------------------


def test_a_report_to_one_server_reaches_a_browser_on_the_other(stack):
    first, second = stack.ports
    robot = vehicle_id(stack, "Alsvinn")
    cookie = session_cookie(second)
    lat = 60.8711

    def is_the_report(message: dict) -> bool:
        return (
            message.get("type") == "vehicle"
            and message.get("id") == robot
            and message.get("lat") == lat
        )

    seen = run_in_own_loop(
        live_messages(
            second,
            cookie,
            is_the_report,
            then=lambda: report(first, stack.keys["Alsvinn"], lat=lat),
        )
    )
    assert seen[0]["type"] == "snapshot"
    assert is_the_report(seen[-1]) and seen[-1]["online"] is True


def test_a_worker_takes_a_job_from_redis_and_its_result_is_in_the_database(stack):
    from celery import Celery

    field_id, farm_id = stack.sql("SELECT id, farm_id FROM fleet_field ORDER BY id LIMIT 1")[0]
    client = Celery(broker=stack.redis_url)
    request = {
        "working_width_m": 12.0,
        "min_turn_radius_m": 4.0,
        "headland_m": None,
        "angle_deg": 90.0,
        "followers": 0,
        "name": "Worker-made coverage",
    }
    client.send_task(
        "tasks.jobs.plan_coverage_job",
        args=[uuid.uuid4().hex, field_id, request, None],
        queue=f"{stack.queue}.heavy",
        serializer="json",
    )
    rows = stack.wait_until(
        lambda: stack.sql(
            "SELECT field_id, source_format, jsonb_array_length(points::jsonb) FROM tasks_route "
            "WHERE farm_id = %s AND name = %s",
            farm_id,
            "Worker-made coverage",
        ),
        "the worker's route in PostgreSQL",
    )
    client.close()
    assert rows[0][0] == field_id and rows[0][1] == "coverage" and rows[0][2] > 2


def sweeps_done(stack: Stack) -> int:
    worker_log = next(log for _, log in stack.processes if log.name == "worker.log")
    lines = worker_log.read_text(errors="replace").splitlines()
    return sum(1 for line in lines if "sweep_liveness[" in line and "succeeded" in line)


def test_beat_drives_the_liveness_sweep_so_a_silent_vehicle_is_offline_once(stack):
    first, second = stack.ports
    tractor = vehicle_id(stack, "Arvaker")

    heard: set[str] = set()

    def map_knows(message: dict) -> bool:
        # The live consumer coalesces vehicle updates, so the two may come in either order.
        if message.get("type") == "event" and message.get("vehicle") == tractor:
            heard.add(message.get("kind"))
        if message.get("type") == "vehicle" and message.get("id") == tractor:
            heard.add("online" if message.get("online") else "shown offline")
        return {"offline", "shown offline"} <= heard

    # One report to the first process, then silence; the browser is on the second.
    run_in_own_loop(
        live_messages(
            second,
            session_cookie(second),
            map_knows,
            then=lambda: report(first, stack.keys["Arvaker"]),
        )
    )

    def offline_events() -> list[tuple]:
        return stack.sql(
            "SELECT id FROM vehicles_event WHERE vehicle_id = %s AND kind = %s", tractor, "offline"
        )

    stack.wait_until(offline_events, "the offline event in PostgreSQL")
    after = sweeps_done(stack)
    stack.wait_until(lambda: sweeps_done(stack) >= after + 3, "three more sweeps")
    assert len(offline_events()) == 1
    assert stack.sql("SELECT online FROM vehicles_vehicle WHERE id = %s", tractor) == [(False,)]


def farmer_command(port: int, body: dict) -> None:
    """A farmer's command through the API, logged in as a browser is (session, CSRF)."""
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as browser:
        log_in(browser)
        answer = browser.post(
            "/api/v1/tasks/", json=body, headers={"X-CSRFToken": browser.cookies["csrftoken"]}
        )
        assert answer.status_code in (200, 201), answer.text[-500:]


def test_a_stop_through_one_server_rings_the_doorbell_waiting_on_the_other(stack):
    first, second = stack.ports
    url = f"http://127.0.0.1:{first}/api/agent/v1/wait"
    headers = {"Authorization": f"Bearer {stack.keys['Alsvinn']}"}
    known = httpx.post(url, json={"revision": None}, headers=headers, timeout=10).json()
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(
            httpx.post, url, json={"revision": known["revision"]}, headers=headers, timeout=60
        )
        time.sleep(0.5)
        assert not pending.done(), "the doorbell answered before the Stop"
        farmer_command(second, {"vehicle": vehicle_id(stack, "Alsvinn"), "kind": "stop"})
        # Within 10 s, so the ring crossed Redis: the server's own wait is 20 s.
        answer = pending.result(timeout=10)
    assert answer.status_code == 200
    assert answer.json()["revision"] == known["revision"] + 1
