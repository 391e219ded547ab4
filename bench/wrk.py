"""wrk as the load generator: a C program beside the server costs it far less than Python would.

`bench/report.lua` posts reports (or the same bodies to a yardstick's path) with
rising seq, each key one vehicle; the boot ids start with a prefix of the
caller's, so what was stored can be counted in the database afterwards.
"""

from __future__ import annotations

import json
import resource
import secrets
import subprocess
from pathlib import Path

from bench.common import load_average

SCRIPT = Path(__file__).with_name("report.lua")
THREADS, CONNECTIONS = 2, 32
REPORT_PATH = "/api/agent/v1/report"


def boot_prefix() -> str:
    return "wrk" + secrets.token_hex(4)


def run(
    url: str,
    keys: list[str],
    seconds: float,
    *,
    path: str = REPORT_PATH,
    batch: int = 1,
    boot: str | None = None,
    connections: int = CONNECTIONS,
) -> dict:
    """One wrk run: its figures, with requests a second and wrk's own CPU."""
    boot = boot or boot_prefix()
    command = [
        "wrk",
        f"-t{THREADS}",
        f"-c{connections}",
        f"-d{seconds:.0f}s",
        "--timeout",
        "10s",
        "-s",
        str(SCRIPT),
        url,
        "--",
        path,
        str(batch),
        boot,
        str(THREADS),
        *keys,
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(command, capture_output=True, text=True, timeout=seconds + 60)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0 or not done.stdout.strip():
        raise RuntimeError(f"wrk failed: {done.stderr.strip() or done.stdout.strip()}")
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    figures |= {
        "path": path,
        "samples_per_report": batch,
        "boot_prefix": boot,
        "requests_per_s": round(figures["ok"] / figures["seconds"], 1),
        "samples_per_s": round(figures["ok"] * batch / figures["seconds"], 1),
        "wrk_cpu_pct_of_one_core": round(100 * cpu / figures["seconds"], 1),
        "load_average_after": load_average(),
    }
    return figures
