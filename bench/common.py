"""What every benchmark shares: the machine's description, percentiles, tables, results files.

No pass/fail on time anywhere: a figure is printed beside the issue's limit and the
reader judges. The limits are here only so every table names the same numbers.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
from datetime import UTC, datetime
from pathlib import Path

RESULTS_DIR = Path(__file__).resolve().parent / "results"

# The limits (issue 8), printed beside the figures; never asserted.
LIMITS = {
    "single_reports_per_s": ">= 1000",
    "batch_samples_per_s": ">= 20000",
    "live_p99_ms": "<= 100",
    "big_fleet_live_p99_ms": "<= 250",  # 1,000 vehicles at 1 Hz, 50 dashboards (issue 18)
    "track_simplified_ms": "<= 300",
    "stop_latency_ms": "<= 250",
    "agent_rss_mb": "<= 60",
    "agent_cpu_pct": "<= 5",
}


def load_average() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def machine() -> dict:
    with open("/proc/meminfo") as meminfo:
        total_kb = int(meminfo.readline().split()[1])
    return {
        "cores": os.cpu_count(),
        "memory_gib": round(total_kb / 1024 / 1024, 1),
        "python": platform.python_version(),
        "cpu": _cpu_model(),
    }


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def percentile(values: list[float], pct: float) -> float | None:
    """Nearest-rank percentile; None for no values (never a made-up zero)."""
    if not values:
        return None
    ordered = sorted(values)
    rank = max(0, min(len(ordered) - 1, round(pct / 100 * len(ordered) + 0.5) - 1))
    return ordered[rank]


def latency_summary(seconds: list[float]) -> dict:
    """p50/p99/max in milliseconds of a list of durations in seconds."""
    ms = [s * 1000 for s in seconds]
    return {
        "count": len(ms),
        "p50_ms": _round(percentile(ms, 50)),
        "p99_ms": _round(percentile(ms, 99)),
        "max_ms": _round(max(ms) if ms else None),
        "mean_ms": _round(statistics.fmean(ms) if ms else None),
    }


def _round(value: float | None, digits: int = 1) -> float | None:
    return None if value is None else round(value, digits)


def print_table(title: str, rows: list[tuple]) -> None:
    """Rows of (what, figure, limit-or-note); the first row is the header."""
    widths = [max(len(str(row[i])) for row in rows) for i in range(len(rows[0]))]
    print(f"\n{title}")
    for n, row in enumerate(rows):
        cells = zip(row, widths, strict=True)
        print("  " + "  ".join(str(cell).ljust(width) for cell, width in cells))
        if n == 0:
            print("  " + "  ".join("-" * width for width in widths))


def write_result(name: str, config: str, figures: dict, load_before: list[float]) -> Path:
    """bench/results/NAME.CONFIG.json; with BENCH_TAG set (an A/B run), NAME.CONFIG.TAG.json."""
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    tag = os.environ.get("BENCH_TAG", "")
    path = RESULTS_DIR / f"{name}.{config}{'.' + tag if tag else ''}.json"
    document = {
        "benchmark": name,
        "configuration": config,
        "tag": tag,
        "server_environment": {k: os.environ[k] for k in ("AGENT_DB_THREAD",) if k in os.environ},
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "load_average_before": load_before,
        "load_average_after": load_average(),
        "limits": LIMITS,
        "figures": figures,
    }
    path.write_text(json.dumps(document, indent=2) + "\n")
    return path
