"""make demo: migrate, seed the demo farm, run the server and the simulated fleet together.

Ctrl-C stops both cleanly. Nothing but Python is needed: SQLite, the in-memory
channel layer and in-process jobs are the embedded default.
"""

import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VAR = Path(os.environ.get("FLEET_VAR_DIR", ROOT / "var"))
KEYS = VAR / "demo-keys.json"
HOST, PORT = "127.0.0.1", int(os.environ.get("DEMO_PORT", "8000"))
PY = sys.executable


def manage(*args: str) -> None:
    subprocess.run([PY, "manage.py", *args], cwd=ROOT, check=True)


def wait_for_server(url: str, seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            urllib.request.urlopen(url + "login/", timeout=1)
            return
        except OSError:
            time.sleep(0.3)
    raise SystemExit(f"the server did not answer on {url} within {seconds:.0f} s")


def main() -> None:
    VAR.mkdir(parents=True, exist_ok=True)
    manage("migrate", "--noinput", "-v0")
    manage("seed_demo", "--keys-file", str(KEYS))
    url = f"http://{HOST}:{PORT}/"
    # The server exactly as deploy/systemd and `make bench` start it (no access
    # log: nginx keeps that in production, and the benchmarks measure it without).
    server = subprocess.Popen(
        [PY, "-m", "fleet.server", "--host", HOST, "--port", str(PORT)], cwd=ROOT
    )
    # Without Redis there is no Celery beat: run_jobs runs the same schedule in-process.
    children = [server, subprocess.Popen([PY, "manage.py", "run_jobs"], cwd=ROOT)]
    try:
        wait_for_server(url)
        fleet = subprocess.Popen(
            [PY, "-m", "agents", "fleet", "--server", url.rstrip("/"), "--keys-file", str(KEYS)],
            cwd=ROOT,
        )
        children.append(fleet)
        print(
            f"\n  Demo farm on {url}  (log in as farmer / apelsvoll)\n"
            f"  Admin: {url}admin/   API docs: {url}api/docs/   Ctrl-C stops.\n",
            flush=True,
        )
        while all(child.poll() is None for child in children):
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        for child in reversed(children):
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        for child in children:
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()


if __name__ == "__main__":
    main()
