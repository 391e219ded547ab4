"""ROS is loaded only when asked for: the rest of `agents` runs where rospy is absent."""

import subprocess
import sys

import pytest

from agents.ros.__main__ import main, split_ros_args

REPO_ROOT = __file__.rsplit("/tests/", 1)[0]


def modules_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, check=True
    ).stdout
    return set(out.split())


def test_the_agents_cli_never_imports_the_ros_adapter_or_rospy():
    loaded = modules_after("import agents.cli, agents.fleet, agents.behaviours.robot")
    assert not {m for m in loaded if m.startswith("agents.ros") or m == "rospy"}


def test_the_adapter_logic_imports_without_rospy():
    loaded = modules_after("import agents.ros.adapter, agents.ros.hardware, agents.ros.sim_model")
    assert "rospy" not in loaded and "agents.ros.bridge" not in loaded


def test_ros_remappings_are_kept_apart_from_our_arguments():
    ours, remaps = split_ros_args(
        ["adapter", "--config", "r.toml", "/gps/fix:=/ublox/fix", "__name:=alsvinn_adapter"]
    )
    assert ours == ["adapter", "--config", "r.toml"]
    assert remaps == ["/gps/fix:=/ublox/fix", "__name:=alsvinn_adapter"]


def test_check_config_prints_the_config_or_names_the_problem(tmp_path, capsys):
    good = tmp_path / "robot.toml"
    good.write_text('[topics]\nfix = "/ublox/fix"\n')
    assert main(["check-config", str(good)]) == 0
    assert '"fix": "/ublox/fix"' in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text("[topics]\ngps = 1\n")
    assert main(["check-config", str(bad)]) == 2
    assert "topics.gps" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["adapter", "sim-robot"])
def test_the_ros_commands_need_a_config(command, capsys):
    with pytest.raises(SystemExit):
        main([command])
    assert "--config" in capsys.readouterr().err


def test_the_key_can_come_from_a_file_but_not_an_empty_one(tmp_path):
    from agents.ros.__main__ import _read_key

    key = tmp_path / "key"
    key.write_text("s3cret-key\n")
    assert _read_key(str(key)) == "s3cret-key"
    key.write_text("\n")
    with pytest.raises(SystemExit, match="empty"):
        _read_key(str(key))
