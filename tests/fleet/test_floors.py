"""Every module of the server stands on a floor of the import-linter contract
(pyproject.toml, `lint-imports` in `make test`): one left out is checked by nobody."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
APPS = ("fleet", "vehicles", "tasks")


def _placed() -> set[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    floors = config["tool"]["importlinter"]["contracts"][0]
    names = set()
    for layer in floors["layers"]:
        for part in layer.replace("|", ":").split(":"):
            names.add(part.strip())
    return names


def _modules() -> list[str]:
    found = []
    for app in APPS:
        for path in (ROOT / app).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if "migrations" in parts or parts[-1] == "__init__":
                continue
            found.append(".".join(parts))
    return found


def test_every_module_of_the_server_stands_on_a_floor():
    placed = _placed()

    def on_a_floor(module: str) -> bool:
        parts = module.split(".")
        return any(".".join(parts[:n]) in placed for n in range(1, len(parts) + 1))

    assert [m for m in _modules() if not on_a_floor(m)] == []
