#!/usr/bin/env bash
# make serve: the production shape on this machine, against PostgreSQL and Redis on
# 127.0.0.1: migrate, collect static files, seed the demo farm, then the server as
# deploy/systemd/fleet-web.service starts it (python -m fleet.server --workers N, the
# processes sharing one port), a Celery worker per queue and Celery beat.
# Ctrl-C stops them all.
#
#   WORKERS=2 PORT=8001 make serve            (the defaults)
#   DATABASE_URL=... REDIS_URL=... make serve (other servers)
#
# There is no proxy here (in production nginx terminates TLS in front of the port):
# see deploy/ and docs/deployment.md.
set -euo pipefail
cd "$(dirname "$0")/.."

BIN=${BIN:-.venv/bin}
WORKERS=${WORKERS:-2}
PORT=${PORT:-8001}
export DATABASE_URL=${DATABASE_URL:-postgres://postgres@127.0.0.1:5432/fleet}
export REDIS_URL=${REDIS_URL:-redis://127.0.0.1:6379/0}
export FLEET_PROFILE=${FLEET_PROFILE:-dev}
export FLEET_VAR_DIR=${FLEET_VAR_DIR:-$PWD/var}
QUEUE=${CELERY_QUEUE:-fleet}
mkdir -p "$FLEET_VAR_DIR"

"$BIN/python" - <<'PY'
"""Both services must answer; the database is created if it is missing."""
import os, sys
import psycopg, redis
from urllib.parse import urlparse

url = urlparse(os.environ["DATABASE_URL"])
name = url.path.lstrip("/")
try:
    with psycopg.connect(os.environ["DATABASE_URL"].replace(f"/{name}", "/postgres", 1),
                         autocommit=True, connect_timeout=3) as admin:
        if not admin.execute("SELECT 1 FROM pg_database WHERE datname = %s", (name,)).fetchone():
            admin.execute(f'CREATE DATABASE "{name}"')
            print(f"serve: created database {name}")
except psycopg.OperationalError as problem:
    sys.exit(f"serve: PostgreSQL at {url.hostname}:{url.port or 5432} does not answer: {problem}")
try:
    redis.Redis.from_url(os.environ["REDIS_URL"], socket_connect_timeout=3).ping()
except redis.RedisError as problem:
    sys.exit(f"serve: Redis at {os.environ['REDIS_URL']} does not answer: {problem}")
PY

"$BIN/python" manage.py migrate --noinput -v0
"$BIN/python" manage.py collectstatic --noinput -v0
"$BIN/python" manage.py seed_demo --keys-file "$FLEET_VAR_DIR/serve-keys.json"

pids=()
stop() {
    trap - EXIT INT TERM
    kill -TERM "${pids[@]}" 2>/dev/null || true
    wait "${pids[@]}" 2>/dev/null || true
}
trap stop EXIT INT TERM

"$BIN/python" -m fleet.server --host 127.0.0.1 --port "$PORT" --workers "$WORKERS" &
pids+=($!)
echo "serve: fleet server ($WORKERS processes) on http://127.0.0.1:$PORT/"
"$BIN/celery" -A fleet worker -Q "$QUEUE" --concurrency 1 --hostname "quick@%h" \
    --loglevel WARNING &
pids+=($!)
"$BIN/celery" -A fleet worker -Q "$QUEUE.heavy" --concurrency 1 --hostname "heavy@%h" \
    --loglevel WARNING &
pids+=($!)
"$BIN/celery" -A fleet beat --loglevel WARNING \
    --schedule "$FLEET_VAR_DIR/celerybeat-schedule" &
pids+=($!)

echo "serve: log in as farmer / apelsvoll; the simulated fleet (optional):"
echo "  $BIN/python -m agents fleet --server http://127.0.0.1:$PORT --keys-file $FLEET_VAR_DIR/serve-keys.json"
echo "serve: Ctrl-C stops everything"
# Whichever process ends first (a crash, or Ctrl-C) stops the rest.
wait -n "${pids[@]}"
