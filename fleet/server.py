"""`python -m fleet.server [--host H] [--port P] [--workers N]`: the server process as deployed.

One entry point for `make demo`, `make serve`, the systemd units, the benchmarks
and the integration tests, so what is measured and tested is what runs. Behind
it is uvicorn (uvloop, httptools, websockets), chosen by measurement against
Daphne and Hypercorn (docs/deployment.md, `python -m bench.servers`): it hands
the application a request's body as it arrives, so fleet.body_limit refuses an
oversized one before anything holds it, and it takes reports fastest.

`--workers N` starts N processes sharing the port. That needs Redis
(`REDIS_URL`): with the embedded default the live map's messages and the agents'
doorbell live in one process's memory, so a second process would show each
farmer only the vehicles that happened to report to it. Refused there.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

APP = "fleet.served:application"
# A browser's websocket frame is a command or a ping; a megabyte is plenty.
WS_MAX_BYTES = 1024 * 1024
# Seconds a stopping server waits for open requests: a doorbell waits up to 20 s,
# and the agents ask again, so there is no need to hold a restart for it.
GRACEFUL_STOP_S = 5


def parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m fleet.server", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (8000)")
    parser.add_argument(
        "--workers", type=int, default=1, help="processes sharing the port (1; more need REDIS_URL)"
    )
    parser.add_argument("--access-log", metavar="FILE", help="write one line per request here")
    parser.add_argument("--log-level", default="warning", help="the server's own log (warning)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    return args


def check_settings(workers: int) -> str | None:
    """Why these settings cannot run `workers` processes, or None when they can."""
    os.environ.setdefault("DJANGO_SETTINGS_MODULE", "fleet.settings")
    from django.conf import settings

    from fleet.env import BadSetting

    try:
        layer = str(settings.CHANNEL_LAYERS["default"]["BACKEND"])
    except BadSetting as problem:
        return str(problem)
    if workers > 1 and layer.endswith("InMemoryChannelLayer"):
        return (
            f"--workers {workers} needs REDIS_URL: without it the live map and the agents' "
            "doorbell live in one process's memory, and a second process would show each "
            "farmer only the vehicles that reported to it. Run one process or set REDIS_URL."
        )
    return None


def log_config(access_log: str | None, level: str) -> dict[str, Any]:
    from uvicorn.config import LOGGING_CONFIG

    config = {**LOGGING_CONFIG, "handlers": dict(LOGGING_CONFIG["handlers"])}
    config["loggers"] = {
        name: {**logger, "level": level.upper()}
        for name, logger in LOGGING_CONFIG["loggers"].items()
    }
    if access_log:
        config["handlers"]["access"] = {
            "formatter": "access",
            "class": "logging.FileHandler",
            "filename": access_log,
        }
        config["loggers"]["uvicorn.access"]["level"] = "INFO"
    return config


def main(argv: list[str] | None = None, app: str = APP) -> int:
    """`app` is for the benchmarks' yardstick only (bench/raw_server.py): another
    application behind the very same server and options."""
    args = parse(argv)
    problem = check_settings(args.workers)
    if problem:
        print(f"fleet.server: {problem}", file=sys.stderr)
        return 2
    import uvicorn

    uvicorn.run(
        app,
        host=args.host,
        port=args.port,
        workers=args.workers,
        loop="uvloop",
        http="httptools",
        ws="websockets-sansio",
        ws_max_size=WS_MAX_BYTES,
        lifespan="off",  # Django has no startup or shutdown hooks to run
        # Behind the TLS proxy (deploy/nginx) the client's address and scheme come
        # from its X-Forwarded-* headers, trusted only from FORWARDED_ALLOW_IPS.
        proxy_headers=True,
        forwarded_allow_ips=os.environ.get("FORWARDED_ALLOW_IPS", "127.0.0.1"),
        server_header=False,
        access_log=bool(args.access_log),
        log_config=log_config(args.access_log, args.log_level),
        timeout_graceful_shutdown=GRACEFUL_STOP_S,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
