"""A robot's agent process loads only what a robot uses (issue 8: at most 60 MB resident).

Pillow is for the tractor's camera frames, pynmeagps for a real GNSS receiver, and the
tractor's and the station's behaviours for those vehicles; httpx is not the agent's at
all any more. A robot that imports any of them at start-up pays for it in memory.
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOT_FOR_A_ROBOT = (
    "PIL",
    "pynmeagps",
    "httpx",
    "agents.hardware.nmea",
    "agents.behaviours.tractor",
    "agents.behaviours.charger",
)

SCRIPT = """
import argparse, sys
from agents.cli import add_run_arguments, build_agent
parser = argparse.ArgumentParser()
add_run_arguments(parser)
args = parser.parse_args(["--server", "http://127.0.0.1:9", "--key", "k", "--kind", sys.argv[1]])
agent = build_agent(args)
for _ in range(3):
    agent.runner.tick()
agent.m2m.close()
print(" ".join(m for m in sys.argv[2:] if m in sys.modules))
"""


def loaded_after_a_few_steps(kind: str) -> set[str]:
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, kind, *NOT_FOR_A_ROBOT],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    return set(result.stdout.split())


def test_a_robot_agent_loads_no_camera_nmea_tractor_station_or_httpx_code():
    assert loaded_after_a_few_steps("robot") == set()


def test_a_tractor_loads_pillow_when_it_takes_its_first_frame_and_not_the_station():
    # Its first step is due a camera frame, so Pillow is there by then.
    assert loaded_after_a_few_steps("tractor") == {"PIL", "agents.behaviours.tractor"}
