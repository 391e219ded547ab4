"""Which commands each kind of vehicle understands: the paper's Table 1, in one place."""

from django.db import models
from django.utils.translation import gettext_lazy as _


class Kind(models.TextChoices):
    MANNED_TRACTOR = "manned_tractor", _("Manned tractor")
    ROBOT_TRACTOR = "robot_tractor", _("Robot tractor")
    CHARGING_STATION = "charging_station", _("Charging station")


class Command(models.TextChoices):
    GO_TO_FIELD = "go_to_field", _("Go to field")
    FOLLOW_LEADER = "follow_leader", _("Follow leader")
    FOLLOW_WAYPOINTS = "follow_waypoints", _("Follow waypoints")
    GO_TO_CHARGING_STATION = "go_to_charging_station", _("Go to charging station")
    PLUG_CABLE = "plug_cable", _("Plug cable")
    UNPLUG_CABLE = "unplug_cable", _("Unplug cable")
    STOP = "stop", _("Stop")
    RELEASE = "release", _("Release")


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
