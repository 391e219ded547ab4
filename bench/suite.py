"""One configuration's benchmarks, in a process of its own (Django is set up once per process).

`python -m bench` starts this once per configuration with that configuration's
environment (DATABASE_URL, REDIS_URL, FLEET_VAR_DIR); it provisions the
throwaway database, starts the server and runs the benchmarks in turn.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import django

from bench.common import load_average, write_result

BENCHMARKS = ["ingest", "live", "track", "stop", "agent", "work"]


@dataclass
class Context:
    config_name: str
    tmp: Path
    server: object
    demo: dict
    farmer: object
    scale: float
    extra: dict = field(default_factory=dict)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.suite")
    parser.add_argument("--config", required=True)
    parser.add_argument("--only", default=",".join(BENCHMARKS))
    parser.add_argument("--scale", type=float, default=1.0, help="shorter (<1) or longer runs")
    args = parser.parse_args(argv)
    django.setup()
    from bench import provision
    from bench.stack import Server

    tmp = Path(os.environ["FLEET_VAR_DIR"])
    demo = provision.demo_farm(tmp)
    # The deployed shapes (docs/deployment.md): the embedded default is one server
    # process (its in-memory channel layer lives inside it); production has several.
    workers = os.environ.get("BENCH_WORKERS", "1" if args.config == "embedded" else "2")
    with Server(workers=int(workers)) as server:
        ctx = Context(args.config, tmp, server, demo, provision.farmer(), args.scale)
        for name in args.only.split(","):
            _one(name.strip(), ctx)
    return 0


def _one(name: str, ctx: Context) -> None:
    module = importlib.import_module(f"bench.{name}")
    before = load_average()
    print(f"\n== {name} ({ctx.config_name}), load average before: {before}", flush=True)
    figures = module.run(ctx)
    ctx.extra[name] = figures  # a later benchmark may compare (season: ingest on empty)
    if figures is not None:
        path = write_result(name, ctx.config_name, figures, before)
        print(f"   written to bench/results/{path.name}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
