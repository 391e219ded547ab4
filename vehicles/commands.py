"""Which commands each kind of vehicle understands: the paper's Table 1, in one place."""

from django.db import models


class Kind(models.TextChoices):
    MANNED_TRACTOR = "manned_tractor", "Manned tractor"
    ROBOT_TRACTOR = "robot_tractor", "Robot tractor"
    CHARGING_STATION = "charging_station", "Charging station"


class Command(models.TextChoices):
    GO_TO_FIELD = "go_to_field", "Go to field"
    FOLLOW_LEADER = "follow_leader", "Follow leader"
    FOLLOW_WAYPOINTS = "follow_waypoints", "Follow waypoints"
    GO_TO_CHARGING_STATION = "go_to_charging_station", "Go to charging station"
    PLUG_CABLE = "plug_cable", "Plug cable"
    UNPLUG_CABLE = "unplug_cable", "Unplug cable"
    STOP = "stop", "Stop"
    RELEASE = "release", "Release"


# Table 1 of the paper, in the order the contextual menu shows them. The manned
# tractor has no commands: its menu shows battery and the roof camera instead.
COMMANDS_BY_KIND: dict[str, list[str]] = {
    Kind.ROBOT_TRACTOR: [
        Command.GO_TO_FIELD,
        Command.FOLLOW_LEADER,
        Command.FOLLOW_WAYPOINTS,
        Command.GO_TO_CHARGING_STATION,
        Command.STOP,
    ],
    Kind.CHARGING_STATION: [Command.PLUG_CABLE, Command.UNPLUG_CABLE, Command.STOP],
    Kind.MANNED_TRACTOR: [],
}

# Stop and Release are flags, not tasks: every vehicle takes them, the manned tractor too
# (its agent holds its simulated driver, and its cab shows the Stop).
FLAGS = {Command.STOP, Command.RELEASE}

MOTION_COMMANDS = {
    Command.GO_TO_FIELD,
    Command.FOLLOW_LEADER,
    Command.FOLLOW_WAYPOINTS,
    Command.GO_TO_CHARGING_STATION,
}


def accepts(kind: str, command: str) -> bool:
    if kind not in COMMANDS_BY_KIND:
        return False
    return command in FLAGS or command in COMMANDS_BY_KIND[kind]
