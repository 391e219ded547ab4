"""The ASGI servers side by side, in one run: the figures that chose fleet.server's.

Daphne, uvicorn (as deployed: `python -m fleet.server`) and Hypercorn, each one
process serving fleet.asgi on the embedded default (SQLite in WAL mode), each on
its own copy of the same seeded database:

- websocket: the live map's socket opens with a farmer's session and shows a report;
- report rate: wrk, 2 threads x 32 connections, one-sample reports with rising seq
  (bench/report.lua), each wrk thread one vehicle;
- hostile body: an anonymous 400 MB form POST to /login/ (urlencoded and multipart
  with Content-Length, urlencoded chunked without one), a fresh server for each,
  while 3 agents report at 5 Hz beside it: the answer and when it came, the
  server's memory growth, and the agents' report latency before and during.

A server that has not answered when its memory has grown by MEMORY_CAP_MB, or
after DEADLINE_S, is stopped there: that is the figure.

    python -m bench.servers [--only daphne,uvicorn,hypercorn] [--seconds 10] [--rounds 2]
                            [--body-mb 400]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import psutil

from bench import wrk
from bench.common import latency_summary, load_average, print_table, write_result
from bench.stack import ROOT, discard, embedded_config, free_port

MEMORY_CAP_MB = 1500.0  # Daphne parsed a 400 MB form into 5 GB (issue 16)
DEADLINE_S = 30.0
AGENTS, AGENT_INTERVAL_S = 3, 0.2
CHUNK = 1024 * 1024


def commands(port: int) -> dict[str, list[str]]:
    py, app = sys.executable, "fleet.asgi:application"
    return {
        "daphne": [py, "-m", "daphne", "-b", "127.0.0.1", "-p", str(port), "-v", "0", app],
        "uvicorn": [py, "-m", "fleet.server", "--host", "127.0.0.1", "--port", str(port)],
        "hypercorn": [py, "-m", "hypercorn", "-b", f"127.0.0.1:{port}", "-k", "uvloop", app],
    }


@dataclass
class Running:
    name: str
    env: dict[str, str]
    port: int = field(default_factory=free_port)
    process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> Running:
        self.port = free_port()
        self.process = subprocess.Popen(
            commands(self.port)[self.name],
            cwd=ROOT,
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        import httpx

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and self.process.poll() is None:
            try:
                httpx.get(self.url + "/login/", timeout=2).raise_for_status()
                return self
            except httpx.HTTPError:
                time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"{self.name} did not start")

    def rss_mb(self) -> float:
        try:
            parent = psutil.Process(self.process.pid)
            return sum(p.memory_info().rss for p in [parent, *parent.children(True)]) / 2**20
        except psutil.NoSuchProcess:
            return 0.0

    def stop(self) -> None:
        """Kill the server and its worker processes (Hypercorn's worker is a child that
        would outlive its parent)."""
        if self.process is None or self.process.poll() is not None:
            return
        try:
            children = psutil.Process(self.process.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            children = []
        self.process.kill()
        self.process.wait(timeout=10)
        for child in children:
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass
        psutil.wait_procs(children, timeout=10)


# --- websocket and report rate ----------------------------------------------------------


async def websocket_works(url: str, farmer, agent) -> bool:
    """The live map's socket: the snapshot, then the report just sent."""
    from websockets.asyncio.client import connect

    from bench.client import Connection
    from bench.load import report_body

    ws_url = url.replace("http", "ws") + "/ws/farms/apelsvoll/live/"
    headers = {"Cookie": farmer.headers()["Cookie"]}
    try:
        async with (
            asyncio.timeout(15),
            connect(ws_url, origin=url, additional_headers=headers) as ws,
        ):
            first = json.loads(await ws.recv())
            connection = await Connection("127.0.0.1", int(url.rsplit(":", 1)[1])).open()
            body = report_body("wscheck0001", 1, 1)
            auth = {"Authorization": f"Bearer {agent.key}", "Content-Type": "application/json"}
            await connection.request("POST", "/api/agent/v1/report", body, auth)
            await connection.close()
            while True:
                frame = json.loads(await ws.recv())
                items = frame.get("messages", [frame])
                if any(
                    m.get("id") == agent.vehicle_id for m in items if m.get("type") == "vehicle"
                ):
                    return first.get("type") == "snapshot"
    except (TimeoutError, OSError, Exception):  # noqa: BLE001 - any failure is "does not work"
        return False


def wrk_rate(url: str, keys: list[str], seconds: float) -> dict:
    return wrk.run(url, keys, seconds)


# --- the hostile body -------------------------------------------------------------------


def form_body(kind: str) -> tuple[str, bytes, bytes, bytes]:
    """A form's content type and its body as (first bytes, a 1 MiB chunk to repeat, last bytes)."""
    if kind == "multipart":
        boundary = "fleetbenchboundary"
        head = (
            f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="x.bin"\r\n'
            "Content-Type: application/octet-stream\r\n\r\n"
        ).encode()
        tail = f"\r\n--{boundary}--\r\n".encode()
        return f"multipart/form-data; boundary={boundary}", head, b"x" * CHUNK, tail
    pair = b"username=" + b"x" * 1014 + b"&"  # 1 KiB name=value pairs
    return "application/x-www-form-urlencoded", b"", pair * 1024, b"password=x"


class HostileClient:
    """One connection sending a huge form body while it reads the answer, each in a thread.

    Blocking sockets: a server that answers and closes while the body is still
    coming resets the connection, and the answer must still be read. `kind` is
    "urlencoded" or "multipart"; `chunked` sends no Content-Length."""

    def __init__(
        self, port: int, kind: str, chunked: bool, total_mb: int, path: str = "/login/"
    ) -> None:
        content_type, head, chunk, tail = form_body(kind)
        size = len(head) + total_mb * len(chunk) + len(tail)
        framing = "Transfer-Encoding: chunked" if chunked else f"Content-Length: {size}"
        self.request = (
            f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n{framing}\r\n"
            f"Content-Type: {content_type}\r\n\r\n"
        ).encode()
        self.pieces = itertools.chain([head], itertools.repeat(chunk, total_mb), [tail])
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.chunked = chunked
        self.sent = 0
        self.status: str | None = None
        self.stop = threading.Event()

    def start(self) -> None:
        threading.Thread(target=self._send, daemon=True).start()
        threading.Thread(target=self._read, daemon=True).start()

    def _send(self) -> None:
        try:
            self.sock.sendall(self.request)
            for data in self.pieces:
                if self.stop.is_set():
                    return
                if not data:
                    continue  # an empty chunk would end a chunked body
                self.sock.sendall(b"%x\r\n%s\r\n" % (len(data), data) if self.chunked else data)
                self.sent += len(data)
            if self.chunked:
                self.sock.sendall(b"0\r\n\r\n")
        except OSError:
            pass

    def _read(self) -> None:
        line = b""
        try:
            while b"\r\n" not in line:
                got = self.sock.recv(4096)
                if not got:
                    break
                line += got
        except OSError:
            pass
        parts = line.split(b"\r\n", 1)[0].decode("latin-1").split()
        self.status = parts[1] if len(parts) > 1 else "connection closed"

    def close(self) -> None:
        self.stop.set()
        self.sock.close()


async def hostile_post(server: Running, kind: str, chunked: bool, total_mb: int) -> dict:
    client = HostileClient(server.port, kind, chunked, total_mb)
    before = peak = server.rss_mb()
    started = time.monotonic()
    client.start()
    while True:
        peak = max(peak, server.rss_mb())
        if client.status is not None:
            outcome = client.status
            break
        if peak - before > MEMORY_CAP_MB:
            outcome = f"no answer, stopped at +{MEMORY_CAP_MB:.0f} MB"
            break
        if time.monotonic() - started > DEADLINE_S:
            outcome = f"no answer in {DEADLINE_S:.0f} s"
            break
        await asyncio.sleep(0.05)
    answered_s = time.monotonic() - started
    # A second's look at the memory after the answer: a server still reading grows on.
    settle = time.monotonic() + 1.0
    while time.monotonic() < settle:
        peak = max(peak, server.rss_mb())
        await asyncio.sleep(0.05)
    client.close()
    return {
        "answer": outcome,
        "seconds_to_answer": round(answered_s, 2),
        "body_sent_mb": round(client.sent / 2**20, 1),
        "rss_before_mb": round(before, 1),
        "rss_growth_mb": round(peak - before, 1),
    }


async def agent_loop(server: Running, agent, until: float, reports: list) -> None:
    """One vehicle at 5 Hz: (sent at, "ok" | "failed" | "stalled", seconds) per report."""
    from bench.client import Connection
    from bench.load import report_body

    seq, boot = 0, f"probe{agent.vehicle_id:08d}"
    auth = {"Authorization": f"Bearer {agent.key}", "Content-Type": "application/json"}
    connection = Connection("127.0.0.1", server.port)
    while (sent_at := time.monotonic()) < until:
        seq += 1
        try:
            async with asyncio.timeout(10):
                status, _ = await connection.request(
                    "POST", "/api/agent/v1/report", report_body(boot, seq, 1), auth
                )
            outcome = "ok" if status == 200 else "failed"
            reports.append((sent_at, outcome, time.monotonic() - sent_at))
        except (OSError, TimeoutError, asyncio.IncompleteReadError):
            reports.append((sent_at, "failed", time.monotonic() - sent_at))
            await connection.close()
        except asyncio.CancelledError:
            # Still waiting when the run ended: a report the server held back.
            reports.append((sent_at, "stalled", time.monotonic() - sent_at))
            raise
        await asyncio.sleep(max(0.0, sent_at + AGENT_INTERVAL_S - time.monotonic()))
    await connection.close()


async def probe_beside_agents(server: Running, agents, kind: str, chunked: bool, mb: int) -> dict:
    reports: list = []
    until = time.monotonic() + 3600
    loops = [asyncio.ensure_future(agent_loop(server, a, until, reports)) for a in agents]
    await asyncio.sleep(2.0)  # the agents' latency before
    probe_from = time.monotonic()
    figures = await hostile_post(server, kind, chunked, mb)
    probe_to = time.monotonic()
    await asyncio.sleep(1.0)
    for loop in loops:
        loop.cancel()
    await asyncio.gather(*loops, return_exceptions=True)
    before = [r for r in reports if r[0] < probe_from]
    during = [r for r in reports if probe_from <= r[0] <= probe_to]
    figures["agents_before"] = latency_summary([sec for _, how, sec in before if how == "ok"])
    figures["agents_during"] = latency_summary([sec for _, how, sec in during if how == "ok"])
    figures["agents_during"] |= {
        "failed": sum(1 for r in during if r[1] == "failed"),
        "stalled": sum(1 for r in during if r[1] == "stalled"),
        "longest_wait_ms": round(1000 * max((r[2] for r in during), default=0.0), 1),
    }
    return figures


# --- the run ------------------------------------------------------------------------------

CASES = [
    ("urlencoded, Content-Length", "urlencoded", False),
    ("multipart, Content-Length", "multipart", False),
    ("urlencoded, chunked", "urlencoded", True),
]


def rates(names: list[str], envs: dict, demo, farmer, seconds: float, rounds: int) -> dict:
    """wrk against each server in turn, the order reversed each round (the machine is
    shared: a neighbour's burst should not land on one server only)."""
    agents = list(demo.values())
    results: dict[str, dict] = {name: {"reports_rounds": []} for name in names}
    for n in range(rounds):
        for name in names if n % 2 == 0 else names[::-1]:
            server = Running(name, envs[name]).start()
            try:
                if n == 0:
                    works = asyncio.run(websocket_works(server.url, farmer, agents[0]))
                    results[name]["websocket_works"] = works
                keys = [a.key for a in agents[:2]]
                results[name]["reports_rounds"].append(wrk_rate(server.url, keys, seconds))
            finally:
                server.stop()
    for figures in results.values():
        done = figures["reports_rounds"]
        figures["reports"] = {
            "requests_per_s": round(sum(r["requests_per_s"] for r in done) / len(done), 1),
            "p50_ms": round(sum(r["p50_ms"] for r in done) / len(done), 1),
            "p99_ms": round(sum(r["p99_ms"] for r in done) / len(done), 1),
            "not_200": sum(r["not_200"] + r["socket_errors"] for r in done),
        }
    return results


def hostile(name: str, env: dict[str, str], demo, mb: int) -> dict:
    """Each case against a fresh server, so one case's leftovers never weigh on the next."""
    agents = list(demo.values())[:AGENTS]
    figures = {}
    for label, kind, chunked in CASES:
        server = Running(name, env).start()
        try:
            figures[label] = asyncio.run(probe_beside_agents(server, agents, kind, chunked, mb))
        finally:
            server.stop()
        print(f"   {name}, {label}: {figures[label]['answer']}", flush=True)
    return figures


def show(results: dict[str, dict], rounds: int) -> None:
    rows: list[tuple] = [("server", "websocket", "reports/s", "p50 / p99 ms", "not 200")]
    for name, f in results.items():
        r = f["reports"]
        each = " + ".join(str(x["requests_per_s"]) for x in f["reports_rounds"])
        rows.append(
            (name, "ok" if f["websocket_works"] else "FAILS", f"{r['requests_per_s']} ({each})",
             f"{r['p50_ms']} / {r['p99_ms']}", r["not_200"])
        )  # fmt: skip
    title = "Report rate (wrk 2 threads x 32 connections, one-sample reports"
    print_table(f"{title}; mean of {rounds} rounds)", rows)
    rows = [("server", "400 MB form POST", "answer", "after s", "RSS growth MB",
             "agents p99 ms before / during", "longest wait ms", "failed / stalled")]  # fmt: skip
    for name, f in results.items():
        for label, h in f["hostile"].items():
            d = h["agents_during"]
            rows.append(
                (name, label, h["answer"], h["seconds_to_answer"], h["rss_growth_mb"],
                 f"{h['agents_before']['p99_ms']} / {d['p99_ms']}", d["longest_wait_ms"],
                 f"{d['failed']} / {d['stalled']}")
            )  # fmt: skip
    print_table("Hostile body to /login/ beside 3 agents reporting at 5 Hz", rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.servers")
    parser.add_argument("--only", default="daphne,uvicorn,hypercorn")
    parser.add_argument("--seconds", type=float, default=10.0, help="wrk's run per server")
    parser.add_argument("--rounds", type=int, default=2, help="wrk runs per server")
    parser.add_argument("--body-mb", type=int, default=400)
    args = parser.parse_args(argv)
    config = embedded_config()
    os.environ.update(config.env)
    import django

    django.setup()
    from django.db import connections

    from bench import provision

    before = load_average()
    print(f"\n== servers (embedded), load average before: {before}", flush=True)
    demo = provision.demo_farm(config.tmp)
    farmer = provision.farmer()
    connections.close_all()
    seeded = config.tmp / "db.sqlite3"
    names = args.only.split(",")
    envs = {}
    try:
        for name in names:
            copy = config.tmp / f"{name}.sqlite3"
            shutil.copy(seeded, copy)
            envs[name] = os.environ | {"DATABASE_URL": f"sqlite:///{copy}"}
        results = rates(names, envs, demo, farmer, args.seconds, args.rounds)
        for name in names:
            results[name]["hostile"] = hostile(name, envs[name], demo, args.body_mb)
    finally:
        discard(config)
    show(results, args.rounds)
    path = write_result("servers", "embedded", results, before)
    print(f"   written to bench/results/{path.name}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
