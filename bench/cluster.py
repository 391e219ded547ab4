"""A throwaway PostgreSQL cluster for the season benchmark: initdb in a temporary
directory, pg_ctl on a free port, removed afterwards. The machine's own PostgreSQL
is shared with other work and is never filled with a season of samples."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

SETTINGS = {
    # A season's COPY writes gigabytes of log: fewer checkpoints while it runs.
    "max_wal_size": "8GB",
    "shared_buffers": "512MB",
    "listen_addresses": "127.0.0.1",
}


class Cluster:
    def __init__(self, port: int) -> None:
        self.port = port
        self.root = Path(tempfile.mkdtemp(prefix="fleet-bench-pg-"))
        self.data = self.root / "data"
        if os.geteuid() == 0:  # PostgreSQL refuses to run as root
            shutil.chown(self.root, "postgres", "postgres")
        self.url = f"postgres://postgres@127.0.0.1:{port}"

    def _run(self, *argv: str) -> None:
        command = ["runuser", "-u", "postgres", "--", *argv] if os.geteuid() == 0 else list(argv)
        subprocess.run(command, check=True, capture_output=True, timeout=300)

    def start(self) -> Cluster:
        initdb, pg_ctl = shutil.which("initdb"), shutil.which("pg_ctl")
        if not initdb or not pg_ctl:
            raise RuntimeError("initdb and pg_ctl are needed for a throwaway cluster")
        self._run(initdb, "-D", str(self.data), "-U", "postgres", "-A", "trust", "--no-sync")
        options = " ".join(f"-c {k}={v}" for k, v in SETTINGS.items())
        options += f" -p {self.port} -k {self.root}"
        log = str(self.root / "postgres.log")
        self._run(pg_ctl, "-D", str(self.data), "-l", log, "-o", options, "-w", "start")
        return self

    def discard(self) -> None:
        pg_ctl = shutil.which("pg_ctl")
        if pg_ctl and (self.data / "postmaster.pid").exists():
            try:
                self._run(pg_ctl, "-D", str(self.data), "-m", "immediate", "-w", "stop")
            except subprocess.CalledProcessError:
                pass
        shutil.rmtree(self.root, ignore_errors=True)
