"""The stack under test: a configuration (embedded or PostgreSQL+Redis) and a real server.

The server is a subprocess started as deployed, `python -m fleet.server`
(docs/deployment.md): one process for the embedded default, whose in-memory
channel layer lives inside it, two workers for PostgreSQL+Redis (BENCH_WORKERS
overrides). It has its own temporary database and the bench's URLconf, which is
the project's plus one trivial view to measure what the framework alone costs.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
PG_URL = os.environ.get("BENCH_PG_URL", "postgres://postgres@127.0.0.1:5432")
# Not Redis db 0: the test suites running beside us use it, and the channel
# layer's group names (farm.<id>) would cross.
REDIS_URL = os.environ.get("BENCH_REDIS_URL", "redis://127.0.0.1:6379/9")


@dataclass
class Config:
    name: str
    tmp: Path
    env: dict[str, str] = field(default_factory=dict)
    pg_database: str | None = None
    cluster: object | None = None

    def describe(self) -> str:
        if self.name == "embedded":
            return "embedded: SQLite (WAL), in-memory channel layer"
        if self.name == "season":
            return "PostgreSQL (a throwaway cluster) + Redis, a season of telemetry"
        return "PostgreSQL + Redis (channel layer and cache)"


def embedded_config() -> Config:
    tmp = Path(tempfile.mkdtemp(prefix="fleet-bench-"))
    return Config(
        "embedded", tmp, _base_env(tmp) | {"DATABASE_URL": f"sqlite:///{tmp / 'db.sqlite3'}"}
    )


def services_config() -> Config | None:
    """A throwaway PostgreSQL database and Redis, or None when either is not answering."""
    import psycopg
    import redis

    try:
        redis.Redis.from_url(REDIS_URL, socket_timeout=2).ping()
        name = f"fleet_bench_{uuid.uuid4().hex[:8]}"
        with psycopg.connect(f"{PG_URL}/postgres", autocommit=True, connect_timeout=3) as pg:
            pg.execute(f'CREATE DATABASE "{name}"')
    except Exception as problem:  # noqa: BLE001 - any failure means "not here"
        print(f"bench: PostgreSQL+Redis not available ({problem}); skipping that column")
        return None
    tmp = Path(tempfile.mkdtemp(prefix="fleet-bench-"))
    return Config(
        "services",
        tmp,
        _base_env(tmp) | {"DATABASE_URL": f"{PG_URL}/{name}", "REDIS_URL": REDIS_URL},
        pg_database=name,
    )


def season_config() -> Config | None:
    """PostgreSQL + Redis as services_config, but the database in a throwaway cluster
    of its own (bench/cluster.py): the season benchmark writes gigabytes into it."""
    import psycopg
    import redis

    from bench.cluster import Cluster

    try:
        redis.Redis.from_url(REDIS_URL, socket_timeout=2).ping()
        cluster = Cluster(free_port()).start()
    except Exception as problem:  # noqa: BLE001 - any failure means "not here"
        print(f"bench: no Redis or no throwaway PostgreSQL ({problem}); skipping the season")
        return None
    with psycopg.connect(f"{cluster.url}/postgres", autocommit=True) as pg:
        pg.execute('CREATE DATABASE "fleet"')
    tmp = Path(tempfile.mkdtemp(prefix="fleet-bench-"))
    env = _base_env(tmp) | {"DATABASE_URL": f"{cluster.url}/fleet", "REDIS_URL": REDIS_URL}
    return Config("season", tmp, env, cluster=cluster)


def _base_env(tmp: Path) -> dict[str, str]:
    return {
        "FLEET_PROFILE": "dev",
        "FLEET_VAR_DIR": str(tmp),
        "DJANGO_SETTINGS_MODULE": "bench.settings",
        "LOG_LEVEL": "ERROR",
    }


def discard(config: Config) -> None:
    shutil.rmtree(config.tmp, ignore_errors=True)
    if config.cluster is not None:
        config.cluster.discard()
    if config.pg_database:
        import psycopg

        with psycopg.connect(f"{PG_URL}/postgres", autocommit=True) as pg:
            pg.execute(f'DROP DATABASE IF EXISTS "{config.pg_database}" WITH (FORCE)')


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Server:
    """`python -m fleet.server` (HTTP and websockets) on a loopback port, started as
    `make demo`, `make serve` and deploy/systemd start it. `module="bench.raw_server"`
    is the yardstick: the same server and options with a raw ASGI app."""

    def __init__(self, workers: int = 2, module: str = "fleet.server") -> None:
        self.workers, self.module = workers, module
        self.port = free_port()
        self.process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> Server:
        command = [
            sys.executable,
            "-m",
            self.module,
            "--host",
            "127.0.0.1",
            "--port",
            str(self.port),
            "--workers",
            str(self.workers),
        ]
        self.process = subprocess.Popen(command, cwd=ROOT, env=os.environ.copy())
        self._wait_ready()
        return self

    def _wait_ready(self, timeout_s: float = 60.0) -> None:
        import httpx

        deadline = time.monotonic() + timeout_s
        answered = 0
        # Both workers must be up: ask until enough answers came that both had a turn.
        while answered < 4 * self.workers:
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.stop()
                raise RuntimeError("the server did not start")
            try:
                httpx.post(f"{self.url}/bench/noop", timeout=2).raise_for_status()
                answered += 1
            except httpx.HTTPError:
                time.sleep(0.2)
        time.sleep(1.0)

    def processes(self) -> list[psutil.Process]:
        parent = psutil.Process(self.process.pid)
        return [parent, *parent.children(recursive=True)]

    def stop(self) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            for child in self.processes():
                child.kill()
            self.process.wait(timeout=5)

    def __enter__(self) -> Server:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


class ProcessMeter:
    """CPU (percent of one core) and resident memory of a set of processes over a run."""

    def __init__(self, processes: list[psutil.Process]) -> None:
        self.processes = processes
        self.rss_max_mb = 0.0
        self._cpu_start = self._cpu()
        self._wall_start = time.monotonic()

    def _cpu(self) -> float:
        total = 0.0
        for process in self.processes:
            try:
                times = process.cpu_times()
                total += times.user + times.system
            except psutil.NoSuchProcess:
                pass
        return total

    def sample(self) -> None:
        rss = 0
        for process in self.processes:
            try:
                rss += process.memory_info().rss
            except psutil.NoSuchProcess:
                pass
        self.rss_max_mb = max(self.rss_max_mb, rss / 2**20)

    def result(self) -> dict:
        self.sample()
        wall = time.monotonic() - self._wall_start
        return {
            "cpu_pct_of_one_core": round(100 * (self._cpu() - self._cpu_start) / wall, 1),
            "rss_max_mb": round(self.rss_max_mb, 1),
            "processes": len(self.processes),
        }
