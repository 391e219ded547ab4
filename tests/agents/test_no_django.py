"""agents/ runs on a vehicle computer without Django: importing all of it must not load it."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import agents

ROOT = Path(__file__).resolve().parents[2]


def all_agent_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(agents.__path__, "agents."))


def test_no_agents_module_imports_django():
    modules = all_agent_modules()
    assert "agents.link" in modules and "agents.behaviours.robot" in modules
    script = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    if name.endswith('__main__'):\n"
        "        continue\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except ModuleNotFoundError as missing:\n"
        "        # An optional vehicle-side dependency (rospy from Debian) may be absent here.\n"
        "        if (missing.name or '').split('.')[0] in ('django', 'agents'):\n"
        "            raise\n"
        "bad = sorted(m for m in sys.modules if m == 'django' or m.startswith('django.'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stdout + result.stderr
