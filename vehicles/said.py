"""What the server and the vehicles say to the farmer, in the farmer's own language.

An event is written when a vehicle reports, when no reader's language is known. So it
is stored twice over: its English text (`Event.message`, for the admin, the e-mails
and API clients that read it) and its words' key and values (`Event.text_key`,
`Event.params`), from which every reader gets it in their language: the API renders
it in the request's language, and each page hands its scripts the templates already
translated (`for_pages`), so a live event is rendered in the browser.

Vehicles speak English on the wire (the agent protocol's language; a robot written by
someone else may say anything at all). The phrases this project's own agents say are
known here, each as a pattern and its template: a phrase that matches is shown
translated, any other exactly as the vehicle said it. The patterns use only what
Python's and JavaScript's regular expressions share, because the browser runs them too.
"""

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from django.utils import translation
from django.utils.formats import number_format
from django.utils.functional import Promise
from django.utils.translation import gettext
from django.utils.translation import gettext_lazy as _

from vehicles.commands import Command

# An event's words. Values are names and numbers; a value under "words" is something a
# vehicle said (shown through PHRASES), one under "task" a task's kind (its label).
EVENT_TEXTS: dict[str, Promise] = {
    "battery_low": _("%(vehicle)s battery at %(battery)s %%"),
    "left_farm": _("%(vehicle)s left the farm boundary"),
    "left_field": _("%(vehicle)s left the field it is working"),
    "leader_lost": _("%(vehicle)s halted: the link to its leader was lost"),
    "charging_started": _("%(vehicle)s started charging at %(battery)s %%"),
    "charging_finished": _("%(vehicle)s finished charging at %(battery)s %%"),
    "offline": _("%(vehicle)s has not reported for %(seconds)s s"),
    "online": _("%(vehicle)s is reporting again"),
    "stop": _("Stop"),
    "stop_by": _("Stop by %(user)s"),
    "stop_all_by": _("Stop all by %(user)s"),
    "stop_all": _("Stop all"),
    "release": _("Stop lifted"),
    "release_by": _("Stop lifted by %(user)s"),
    "task_outcome": _("%(task)s: %(words)s"),
    "import_failed": _("%(file)s: %(problem)s"),
    "import_failed_by": _("%(file)s: %(problem)s (uploaded by %(user)s)"),
    "samples_set_aside": _(
        "%(vehicle)s could not send some samples and set them aside (%(count)s): %(words)s"
    ),
}

# What this project's agents say (agents/behaviours), most specific first. A group is
# (.+) for a name or ([0-9.]+) for a number; the template names them a, b, c in order.
NUMBER = r"([0-9]+(?:\.[0-9]+)?)"
PHRASES: list[tuple[str, Promise]] = [
    (r"joining \(" + NUMBER + r" m to go\)", _("joining (%(a)s m to go)")),
    (r"in the slot", _("in the slot")),
    (r"waiting: leader stopped", _("waiting: leader stopped")),
    (r"waiting: too close to the leader", _("waiting: too close to the leader")),
    (r"waiting: leader link lost", _("waiting: leader link lost")),
    (r"waiting for the leader's position", _("waiting for the leader's position")),
    (
        r"leader link lost: moving clear of the tractor's path",
        _("leader link lost: moving clear of the tractor's path"),
    ),
    (r"waiting: no answer from the server", _("waiting: no answer from the server")),
    (r"waiting: no RTK fix", _("waiting: no RTK fix")),
    (
        r"halted at the farm boundary: give it a new task",
        _("halted at the farm boundary: give it a new task"),
    ),
    (
        r"halted at the farm boundary: the robot would have left the farm",
        _("halted at the farm boundary: the robot would have left the farm"),
    ),
    (r"waiting: queued at (.+)", _("waiting: queued at %(a)s")),
    (
        r"waiting: charging before it carries on \(" + NUMBER + r" %\)",
        _("waiting: charging before it carries on (%(a)s %%)"),
    ),
    (
        r"battery low \(" + NUMBER + r" %\): send it to the charging station",
        _("battery low (%(a)s %%): send it to the charging station"),
    ),
    (r"halted at " + NUMBER + r" % \((.+)\)", _("halted at %(a)s %% (%(b)s)")),
    (r"no charging station known", _("no charging station known")),
    (r"too far from the station \(" + NUMBER + r" m\)", _("too far from the station (%(a)s m)")),
    (
        r"cannot unplug: nothing is plugged into (.+)",
        _("cannot unplug: nothing is plugged into %(a)s"),
    ),
    (r"waiting", _("waiting")),
    (r"halted \((.+)\): (.+)", _("halted (%(a)s): %(b)s")),
    (r"halted \((.+)\)", _("halted (%(a)s)")),
    (r"the cable stays in", _("the cable stays in")),
    (r"the cable goes back to the wall", _("the cable goes back to the wall")),
    # Why a vehicle stopped carrying out a task (agents/directives.py).
    (r"the server no longer gives this task", _("the server no longer gives this task")),
    (r"the server's directive could not be read", _("the server's directive could not be read")),
    (r"the server gives an older task", _("the server gives an older task")),
    (r"the task expired", _("the task expired")),
]
_COMPILED = [(re.compile(f"^{pattern}$"), template) for pattern, template in PHRASES]
NAMES = "abcdefgh"


@dataclass(frozen=True)
class Words:
    """An event's words: a key of EVENT_TEXTS and the values its template names."""

    key: str
    params: Mapping[str, object] = field(default_factory=dict)

    def english(self) -> str:
        with translation.override("en"):
            return self.shown()

    def shown(self) -> str:
        """In the active language."""
        return render(self.key, dict(self.params), "")


def render(key: str, params: dict, fallback: str) -> str:
    """An event's text in the active language; `fallback` (its stored English) for an
    event written before its words were kept, or whose words no longer fit."""
    template = EVENT_TEXTS.get(key)
    if template is None:
        return fallback
    values = {name: _shown(name, value) for name, value in params.items()}
    try:
        return str(template) % values
    except (KeyError, TypeError, ValueError):
        return fallback


def _shown(name: str, value: object) -> str:
    if name == "words":
        return phrase(str(value))
    if name == "task" and value in Command.values:
        return str(Command(value).label)
    if value is None:
        return gettext("unknown")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, float) and value.is_integer():
        value = int(value)  # 5 s, not 5.0 s (as the browser shows it)
    return number_format(value, use_l10n=True, force_grouping=False)


def phrase(said: str) -> str:
    """What a vehicle said, in the active language when it is one of our phrases."""
    for pattern, template in _COMPILED:
        found = pattern.match(said)
        if found:
            values = dict(zip(NAMES, (_number(g) for g in found.groups()), strict=False))
            return str(template) % values
    return said


def _number(group: str) -> str:
    try:
        return number_format(float(group) if "." in group else int(group), use_l10n=True)
    except ValueError:
        return phrase(group)


def for_pages() -> dict:
    """The templates in the active language, for the pages' scripts (static/js/said.js)."""
    return {
        "events": {key: str(template) for key, template in EVENT_TEXTS.items()},
        "phrases": [[pattern, str(template)] for pattern, template in PHRASES],
    }
