"""A real fleet server in a real process, for tests that drive agents over real sockets.

`fleet_server` gives a `python -m fleet.server` process on a free port with its own SQLite file,
migrated and seeded with the demo farm (`seed_demo --keys-file`). It can be
killed and started again on the same port and database (`restart()`), and
offers a logged-in farmer (`farmer()`, the session API with CSRF), `manage()`
and read-only SQL on the database (`query()`).

Migrating takes seconds, so it is done once per session into a template
database that every test copies.

FLEET_SERVER_ROOT may point at another checkout to run the server from (for
example a clean export of HEAD while the working tree is half-edited).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

from agents import demo_farm
from tests.waiting import wait_until as wait_until  # the suite's one way to wait

REPO = Path(__file__).resolve().parents[2]
SERVER_ROOT = Path(os.environ.get("FLEET_SERVER_ROOT") or REPO)
PYTHON = sys.executable


def server_command(port: int) -> list[str]:
    """The server as deployed (fleet/server.py), so the tests run what production runs."""
    return [PYTHON, "-m", "fleet.server", "--host", "127.0.0.1", "--port", str(port)]


FARMER = ("farmer", "apelsvoll")


def free_tcp_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def server_env(db_path: Path) -> dict[str, str]:
    env = {
        **os.environ,
        "DATABASE_URL": f"sqlite:///{db_path}",
        "FLEET_PROFILE": "dev",
        "PYTHONUNBUFFERED": "1",
    }
    env.pop("DJANGO_SETTINGS_MODULE", None)  # manage.py picks fleet.settings itself
    return env


def manage(db_path: Path, *args: str, timeout_s: float = 60.0) -> str:
    result = subprocess.run(
        [PYTHON, "manage.py", *args],
        cwd=SERVER_ROOT,
        env=server_env(db_path),
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    if result.returncode != 0:
        raise RuntimeError(f"manage.py {' '.join(args)} failed:\n{result.stderr[-3000:]}")
    return result.stdout


@dataclass
class FleetServer:
    db_path: Path
    keys: dict[str, str]
    workdir: Path
    port: int = field(default_factory=free_tcp_port)
    process: subprocess.Popen[bytes] | None = None
    log_path: Path | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout_s: float = 120.0) -> None:
        """Start the server and wait until it answers. The deadline is against hanging:
        beside a CPU-heavy process, Django's first page alone can take seconds."""
        self.log_path = self.workdir / f"server-{self.port}-{time.monotonic_ns()}.log"
        log = self.log_path.open("wb")
        self.process = subprocess.Popen(
            server_command(self.port),
            cwd=SERVER_ROOT,
            env=server_env(self.db_path),
            stdout=log,
            stderr=log,
        )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited:\n{self.log_path.read_text()[-3000:]}")
            try:
                httpx.get(self.url + "/login/", timeout=10.0)
                return
            except httpx.HTTPError:
                time.sleep(0.1)
        self.stop()  # never left running behind a failed test
        raise RuntimeError(f"the server did not answer within {timeout_s:.0f} s")

    def kill(self) -> None:
        """Take the server away abruptly, as a crash or a power cut would."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGKILL)
            self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def restart(self) -> None:
        self.kill()
        self.start()

    def manage(self, *args: str) -> str:
        return manage(self.db_path, *args)

    def query(self, sql: str, *params: Any) -> list[tuple]:
        with sqlite3.connect(f"file:{self.db_path}?mode=ro", uri=True, timeout=10) as db:
            return db.execute(sql, params).fetchall()

    def vehicle_id(self, name: str) -> int:
        return int(self.query("SELECT id FROM vehicles_vehicle WHERE name = ?", name)[0][0])

    def farmer(self) -> Farmer:
        return Farmer(self.url)


class Farmer:
    """The farmer's session API: log in once, then JSON with the CSRF header."""

    def __init__(self, url: str) -> None:
        self.client = httpx.Client(base_url=url, timeout=10.0)
        self.client.get("/login/")
        token = self.client.cookies.get("csrftoken", "")
        answer = self.client.post(
            "/login/",
            data={"username": FARMER[0], "password": FARMER[1], "csrfmiddlewaretoken": token},
            headers={"Referer": url + "/login/"},
        )
        if answer.status_code >= 400 or "sessionid" not in self.client.cookies:
            raise RuntimeError(f"farmer login failed: {answer.status_code}")

    def _headers(self) -> dict[str, str]:
        return {
            "X-CSRFToken": self.client.cookies.get("csrftoken", ""),
            "Referer": str(self.client.base_url) + "/",
        }

    def post(self, path: str, body: dict[str, Any]) -> httpx.Response:
        return self.client.post(path, json=body, headers=self._headers())

    def get(self, path: str, **params: Any) -> httpx.Response:
        return self.client.get(path, params=params)

    def command(self, vehicle_id: int, kind: str, **params: Any) -> dict[str, Any]:
        answer = self.post(
            "/api/v1/tasks/", {"vehicle": vehicle_id, "kind": kind, "params": params}
        )
        if answer.status_code not in (200, 201):
            raise RuntimeError(f"command {kind} refused: {answer.status_code} {answer.text}")
        return dict(answer.json())

    def task(self, task_id: int) -> dict[str, Any]:
        return dict(self.get(f"/api/v1/tasks/{task_id}/").json())

    def close(self) -> None:
        self.client.close()


@pytest.fixture(scope="session")
def seeded_template(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    workdir = tmp_path_factory.mktemp("fleet-template")
    db_path = workdir / "db.sqlite3"
    manage(db_path, "migrate", "--noinput", "-v0")
    keys_path = workdir / "keys.json"
    manage(db_path, "seed_demo", "--keys-file", str(keys_path))
    return db_path, json.loads(keys_path.read_text())


@pytest.fixture
def fleet_server(
    seeded_template: tuple[Path, dict[str, str]], tmp_path: Path
) -> Iterator[FleetServer]:
    template, keys = seeded_template
    db_path = tmp_path / "db.sqlite3"
    shutil.copy(template, db_path)
    server = FleetServer(db_path=db_path, keys=keys, workdir=tmp_path)
    server.start()
    try:
        yield server
    finally:
        server.stop()


def route_file(tmp_path: Path, name: str, points_latlon: list[tuple[float, float]]) -> Path:
    """A GeoJSON LineString waypoint file ([lon, lat] as GeoJSON wants)."""
    path = tmp_path / f"{name}.geojson"
    path.write_text(
        json.dumps(
            {
                "type": "Feature",
                "properties": {"name": name},
                "geometry": {
                    "type": "LineString",
                    "coordinates": [[lon, lat] for lat, lon in points_latlon],
                },
            }
        )
    )
    return path


def import_route(server: FleetServer, path: Path, name: str) -> int:
    out = server.manage("import_route", str(path), "--farm", "apelsvoll", "--name", name, "--json")
    return int(json.loads(out.strip().splitlines()[-1])["id"])


class AgentProcess:
    """One `python -m agents run ...` process with its stats file."""

    def __init__(
        self, workdir: Path, server_url: str, key: str, kind: str, name: str, *extra: str
    ) -> None:
        self.stats_path = workdir / f"{name}-stats.json"
        self.log_path = workdir / f"{name}-agent.log"
        self.buffer = workdir / f"{name}-buffer.sqlite3"
        self.command = [
            PYTHON,
            "-m",
            "agents",
            "run",
            "--server",
            server_url,
            "--key",
            key,
            "--kind",
            kind,
            "--name",
            name,
            "--buffer",
            str(self.buffer),
            "--stats-file",
            str(self.stats_path),
            *extra,
        ]
        self._log = self.log_path.open("ab")
        self.process = subprocess.Popen(self.command, cwd=REPO, stdout=self._log, stderr=self._log)

    def stats(self) -> dict[str, Any]:
        try:
            return dict(json.loads(self.stats_path.read_text()))
        except (OSError, ValueError):
            return {}

    def alive(self) -> bool:
        return self.process.poll() is None

    def stop(self, timeout_s: float = 15.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._log.close()
        return int(self.process.returncode)

    def log_tail(self) -> str:
        return self.log_path.read_text(errors="replace")[-4000:]


@pytest.fixture
def agents(tmp_path: Path) -> Iterator[list[AgentProcess]]:
    """Agent processes a test starts; all stopped at the end whatever happened."""
    started: list[AgentProcess] = []
    yield started
    for agent in started:
        agent.stop()


ROBOT_START_M = (20.0, 15.0)  # east, north of the demo farm's yard


def robot_args(start_m: tuple[float, float] = ROBOT_START_M, speedup: float = 10.0) -> list[str]:
    lat, lon = demo_farm.latlon(*start_m)
    return ["--lat", str(lat), "--lon", str(lon), "--heading", "90", "--speedup", str(speedup)]


def start_robot(
    server: FleetServer,
    agents: list[AgentProcess],
    tmp_path: Path,
    *extra: str,
    speedup: float = 10.0,
) -> AgentProcess:
    """The demo's robot tractor Alsvinn as an agent process against `server`."""
    robot = AgentProcess(
        tmp_path,
        server.url,
        server.keys["Alsvinn"],
        "robot",
        "Alsvinn",
        *robot_args(speedup=speedup),
        *extra,
    )
    agents.append(robot)
    return robot


def start_tractor(
    server: FleetServer,
    agents: list[AgentProcess],
    tmp_path: Path,
    start_m: tuple[float, float],
    speedup: float = 10.0,
) -> AgentProcess:
    """The demo's manned tractor Arvaker as an agent process, heading east from `start_m`."""
    tractor = AgentProcess(
        tmp_path,
        server.url,
        server.keys["Arvaker"],
        "tractor",
        "Arvaker",
        *robot_args(start_m, speedup=speedup),
    )
    agents.append(tractor)
    return tractor
