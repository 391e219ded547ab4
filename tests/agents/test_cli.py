"""The command line: arguments, the fleet's plan, and a real agent process end to end."""

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli import main
from agents.fleet import agent_command, parse_kinds, plan_fleet
from tests.agents.fake_server import FakeFleetServer

ROOT = Path(__file__).resolve().parents[2]


def test_help_names_both_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "run" in out and "fleet" in out


def test_run_needs_server_key_and_a_known_kind(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--server", "http://x", "--key", "k", "--kind", "submarine"])
    assert "invalid choice: 'submarine'" in capsys.readouterr().err


def test_the_demo_fleet_plan_knows_kinds_positions_and_tells_the_robot_of_the_station():
    keys = {"Arvaker": "k1", "Alsvinn": "k2", "ACS": "k3", "Mystery": "k4"}
    plans = {p.name: p for p in plan_fleet(keys, parse_kinds("Extra=robot"))}
    assert set(plans) == {"Arvaker", "Alsvinn", "ACS"}  # no kind for Mystery: skipped
    assert (plans["Arvaker"].kind, plans["Alsvinn"].kind, plans["ACS"].kind) == (
        "tractor",
        "robot",
        "charger",
    )
    robot = plans["Alsvinn"].extra_args
    assert robot[robot.index("--station-m2m") + 1] == f"127.0.0.1:{plans['ACS'].m2m_port}"
    assert abs(plans["Alsvinn"].lat - 60.8707) < 0.01
    args = argparse.Namespace(server="http://s", speedup=5.0, buffer_dir="b", log_level="INFO")
    command = agent_command(plans["Alsvinn"], args)
    assert command[1:4] == ["-m", "agents", "run"] and "--speedup" in command


def test_kinds_given_on_the_command_line_are_checked():
    assert parse_kinds("A=robot, B=tractor") == {"A": "robot", "B": "tractor"}
    with pytest.raises(SystemExit, match="must be one of"):
        parse_kinds("A=boat")


def test_the_fleet_runs_every_vehicle_and_ctrl_c_stops_them_cleanly(tmp_path):
    server = FakeFleetServer().start()
    keys = tmp_path / "keys.json"
    keys.write_text(json.dumps({"Arvaker": server.key, "Alsvinn": server.key, "ACS": server.key}))
    fleet = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "agents",
            "fleet",
            "--server",
            server.url,
            "--keys-file",
            str(keys),
            "--speedup",
            "10",
            "--buffer-dir",
            str(tmp_path / "buffers"),
        ],
        cwd=ROOT,
    )
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            boots = {s["_boot"] for s in server.samples_in_order()}
            states = {s["state"] for s in server.samples_in_order()}
            if len(boots) == 3 and {"driving", "at_wall", "idle"} <= states:
                break
            time.sleep(0.2)
        assert len(boots) == 3 and {"driving", "at_wall", "idle"} <= states
        fleet.send_signal(signal.SIGINT)
        assert fleet.wait(timeout=15) == 0
        assert sorted(
            p.name for p in (tmp_path / "buffers").iterdir() if p.suffix == ".sqlite3"
        ) == ["ACS.sqlite3", "Alsvinn.sqlite3", "Arvaker.sqlite3"]
    finally:
        if fleet.poll() is None:
            fleet.kill()
        server.go_away()
