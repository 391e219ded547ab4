"""The headline figures of bench/results/*.json side by side, as a Markdown table."""

from __future__ import annotations

import json
import sys

from bench.common import LIMITS, RESULTS_DIR

CONFIGS = ["embedded", "services"]
# (label, benchmark, path into its figures, limit key)
HEADLINES = [
    ("Single-sample reports/s", "ingest", "single.requests_per_s", "single_reports_per_s"),
    ("  p50 / p99 ms", "ingest", "single.p50_ms|single.p99_ms", None),
    ("Samples/s in batches of 50", "ingest", "batch_50.samples_per_s", "batch_samples_per_s"),
    ("  p50 / p99 ms", "ingest", "batch_50.p50_ms|batch_50.p99_ms", None),
    ("Raw ASGI app requests/s (same server)", "ingest", "raw_asgi.requests_per_s", None),
    ("Bare Django view requests/s", "ingest", "django_view.requests_per_s", None),
    (
        "Raw inserts rows/s (1 / 50 per commit)",
        "ingest",
        "raw_inserts_1_per_commit.rows_per_s|raw_inserts_50_per_commit.rows_per_s",
        None,
    ),
    (
        "Reports / raw inserts at 1 row a commit",
        "ingest",
        "ratios.single_reports_vs_raw_inserts_1_per_commit",
        None,
    ),
    (
        "Batch samples / raw inserts at 50 a commit",
        "ingest",
        "ratios.batch_samples_vs_raw_inserts_50_per_commit",
        None,
    ),
    ("Lost / duplicated samples", "ingest", "single.stored.lost|single.stored.duplicated", None),
    (
        "Live p50 / p99 / max ms",
        "live",
        "latency.p50_ms|latency.p99_ms|latency.max_ms",
        "live_p99_ms",
    ),
    ("  cold start (first 2 s) p99 ms", "live", "warmup_latency.p99_ms", None),
    ("Live coalesced / dropped", "live", "coalesced|dropped", None),
    ("Simplified day track ms", "track", "simplified.median_ms", "track_simplified_ms"),
    ("Full-day GPX export ms", "track", "gpx.median_ms", None),
    (
        "Stop latency p50 / p99 / max ms",
        "stop",
        "latency.p50_ms|latency.p99_ms|latency.max_ms",
        "stop_latency_ms",
    ),
    (
        "  without the doorbell p50 / p99 ms",
        "stop",
        "reports_only.p50_ms|reports_only.p99_ms",
        None,
    ),
    (
        "Worked-area update CPU us/sample, first / last hour",
        "work",
        "first.cpu_us_per_sample|last.cpu_us_per_sample",
        None,
    ),
    ("Robot agent RSS MB", "agent", "rss_max_mb", "agent_rss_mb"),
    ("Robot agent CPU % of a core", "agent", "cpu_pct_of_one_core", "agent_cpu_pct"),
]


def _load() -> dict:
    found = {}
    for path in RESULTS_DIR.glob("*.json"):
        document = json.loads(path.read_text())
        if document.get("tag"):
            continue  # an A/B run beside the headline figures
        found[(document["benchmark"], document["configuration"])] = document
    return found


def _value(figures: dict, dotted: str):
    values = []
    for one in dotted.split("|"):
        value = figures
        for part in one.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        values.append(
            "—" if value is None else f"{value:,}" if isinstance(value, int | float) else str(value)
        )
    return " / ".join(values)


def main(argv: list[str]) -> int:
    found = _load()
    print("\n| figure | embedded | PostgreSQL+Redis | limit |")
    print("| --- | --- | --- | --- |")
    for label, bench, dotted, limit in HEADLINES:
        cells = [
            _value(found[(bench, c)]["figures"], dotted) if (bench, c) in found else "—"
            for c in CONFIGS
        ]
        print(f"| {label} | {cells[0]} | {cells[1]} | {LIMITS.get(limit, '')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
