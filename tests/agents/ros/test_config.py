"""The adapter's config file: defaults, the example, and errors that name the key."""

import json
from pathlib import Path

import pytest

from agents.ros.config import ConfigError, RosConfig, config_from_dict, load_config

EXAMPLE = Path(__file__).resolve().parents[3] / "agents" / "ros" / "example.toml"


def test_the_example_config_documents_exactly_the_defaults():
    assert load_config(EXAMPLE) == RosConfig()


def test_a_json_config_overrides_only_what_it_names(tmp_path):
    path = tmp_path / "robot.json"
    path.write_text(
        json.dumps(
            {"topics": {"fix": "/ublox/fix", "heading_type": "odometry"}, "timeouts": {"fix_s": 1}}
        )
    )
    config = load_config(path)
    assert config.topics.fix == "/ublox/fix" and config.topics.heading_type == "odometry"
    assert config.timeouts.fix_s == 1.0 and config.topics.cmd_vel == "/cmd_vel"


@pytest.mark.parametrize(
    ("raw", "names"),
    [
        ({"topics": {"gps": "/fix"}}, "topics.gps"),
        ({"topic": {}}, "'topic'"),
        ({"timeouts": {"fix_s": "fast"}}, "timeouts.fix_s"),
        ({"timeouts": {"fix_s": 0}}, "timeouts.fix_s"),
        ({"gnss": {"rtk_min_status": 1.5}}, "gnss.rtk_min_status"),
        ({"topics": {"heading_type": "compass"}}, "topics.heading_type"),
        ({"frames": {"yaw_convention": "nwu"}}, "frames.yaw_convention"),
        ({"topics": {"cmd_vel": ""}}, "topics.cmd_vel"),
    ],
)
def test_a_bad_key_or_value_is_refused_with_its_name(raw, names):
    with pytest.raises(ConfigError, match=names.replace(".", r"\.")):
        config_from_dict(raw)


def test_an_unreadable_or_broken_file_says_which_file(tmp_path):
    broken = tmp_path / "robot.toml"
    broken.write_text("[topics\nfix = 1")
    with pytest.raises(ConfigError, match="robot.toml: not valid TOML"):
        load_config(broken)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
