"""Agent footprint: resident memory and CPU of one robot agent in real time, over 30 s.

The real agent (`python -m agents run --kind robot`) against the bench's server,
given a Go to field once it is up so it drives and reports at its moving rate,
as a robot at work does. Start-up (imports, first answer) is left out: the
window opens after a warm-up. BENCH_AGENT_ROOT=DIR runs the agent from another
checkout's `agents/` (an A/B against the same server, on the same machine).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import psutil

from bench.common import LIMITS, print_table
from bench.stack import ROOT, ProcessMeter
from fleet.models import Field
from vehicles.models import TelemetrySample

WARMUP_S, WINDOW_S = 5.0, 30.0


def run(ctx) -> dict | None:
    if ctx.config_name != "embedded":
        return None  # the agent is the same whatever the server stores in; measure it once
    robot = ctx.demo["Alsvinn"]
    buffer = ctx.tmp / "agent-buffer.sqlite3"
    command = [
        sys.executable,
        "-m",
        "agents",
        "run",
        "--server",
        ctx.server.url,
        "--key",
        robot.key,
        "--kind",
        "robot",
        "--name",
        robot.name,
        "--buffer",
        str(buffer),
        "--m2m-port",
        "0",
        "--log-level",
        "WARNING",
    ]
    # `python -m` puts the working directory first on the path, so its agents/ is the one run.
    agent_root = Path(os.environ.get("BENCH_AGENT_ROOT") or ROOT)
    agent = subprocess.Popen(command, cwd=agent_root)
    try:
        figures = _measure(ctx, agent, robot)
        figures["agent_root"] = "" if agent_root == ROOT else agent_root.name
    finally:
        agent.terminate()
        try:
            agent.wait(timeout=10)
        except subprocess.TimeoutExpired:
            agent.kill()
    _show(figures)
    return figures


def _measure(ctx, agent: subprocess.Popen, robot) -> dict:
    time.sleep(WARMUP_S / 2)
    moving = _give_work(ctx, robot.vehicle_id)
    time.sleep(WARMUP_S / 2)
    process = psutil.Process(agent.pid)
    meter = ProcessMeter([process, *process.children(recursive=True)])
    samples_before = TelemetrySample.objects.filter(vehicle_id=robot.vehicle_id).count()
    deadline = time.monotonic() + WINDOW_S
    while time.monotonic() < deadline and agent.poll() is None:
        meter.sample()
        time.sleep(0.5)
    result = meter.result()
    reported = TelemetrySample.objects.filter(vehicle_id=robot.vehicle_id).count()
    return {
        "command": "python -m agents run --kind robot (real time)",
        "window_s": WINDOW_S,
        "task": moving,
        "threads": process.num_threads(),
        "samples_per_s": round((reported - samples_before) / WINDOW_S, 1),
        "cpu_pct_of_one_core": result["cpu_pct_of_one_core"],
        "rss_max_mb": result["rss_max_mb"],
        "uss_mb": round(process.memory_full_info().uss / 2**20, 1),
    }


def _give_work(ctx, vehicle_id: int) -> str:
    field_id = Field.objects.filter(farm__slug="apelsvoll").values_list("id", flat=True).first()
    answer = httpx.post(
        f"{ctx.server.url}/api/v1/tasks/",
        headers=ctx.farmer.headers(),
        json={"vehicle": vehicle_id, "kind": "go_to_field", "params": {"field_id": field_id}},
        timeout=30,
    )
    return "go_to_field" if answer.status_code == 201 else f"none ({answer.status_code})"


def _show(f: dict) -> None:
    rows = [
        ("robot agent", "figure", "limit"),
        ("resident memory, max MB", f["rss_max_mb"], LIMITS["agent_rss_mb"]),
        ("unique memory (USS) MB", f["uss_mb"], ""),
        ("CPU, % of one core", f["cpu_pct_of_one_core"], LIMITS["agent_cpu_pct"]),
        ("samples reported per s", f["samples_per_s"], f"task: {f['task']}"),
    ]
    print_table(f"Agent footprint over {f['window_s']:.0f} s", rows)
