"""`python -m bench`: every benchmark, embedded first, then PostgreSQL+Redis when they answer.

Each configuration runs in its own process against its own throwaway database
(a temporary SQLite file; a temporary PostgreSQL database), which is removed
afterwards. Figures are printed as tables and written to bench/results/*.json.
Last, `servers`: the ASGI servers side by side (bench/servers.py), which chose
the one behind `python -m fleet.server`.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

from bench import summary
from bench.common import load_average
from bench.stack import discard, embedded_config, season_config, services_config
from bench.suite import BENCHMARKS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench")
    parser.add_argument(
        "--config", choices=["embedded", "services", "season", "all"], default="all"
    )
    every = [*BENCHMARKS, "servers"]
    parser.add_argument(
        "--only", default=",".join(every), help=f"comma-separated, from {','.join(every)}"
    )
    parser.add_argument("--scale", default="1.0", help="run length factor (0.3 for a smoke run)")
    args = parser.parse_args(argv)
    only = args.only.split(",")
    suite_only = ",".join(name for name in only if name != "servers")
    failed = 0
    for make in _configs(args.config) if suite_only else ():
        config = make()
        if config is None:
            continue
        print(f"\n#### {config.describe()}; load average {load_average()}", flush=True)
        try:
            failed += subprocess.call(
                [
                    sys.executable,
                    "-m",
                    "bench.suite",
                    "--config",
                    config.name,
                    "--only",
                    suite_only,
                    "--scale",
                    args.scale,
                ],
                env=os.environ | config.env,
            )
        finally:
            discard(config)
    if "servers" in only:
        failed += subprocess.call([sys.executable, "-m", "bench.servers"])
    summary.main([])
    return 1 if failed else 0


def _configs(which: str):
    if which in ("embedded", "all"):
        yield embedded_config
    if which in ("services", "all"):
        yield services_config
    if which == "season":  # a season of telemetry: 20 million samples, ~25 minutes
        yield season_config


if __name__ == "__main__":
    sys.exit(main())
