"""What is wrong with an uploaded file, and where in it, in the farmer's language.

Every message and every place is translated when it is raised (gettext, in
the request's thread, so in the page's language); numbers are written the
language's way ("12,345" in English, "12 345" in Norwegian), so a count is
not read as a decimal.
"""

from django.utils.formats import number_format
from django.utils.translation import gettext as _


class FileProblem(Exception):
    """A file the product refuses, with the place a farmer can look at.

    `where` is in the file's own terms ("line 7", "row 3", "feature 2",
    "placemark 'Row 4'") so the farmer can open the file and find it; empty
    when the problem is the file as a whole (empty, too big, unknown kind).
    """

    def __init__(self, message: str, where: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.where = where

    def __str__(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message

    def as_dict(self) -> dict[str, str]:
        return {"error": self.message, "where": self.where}


def whole(count: float) -> str:
    """A count with the language's thousands separator: 100,000 / 100 000."""
    return number_format(round(count), use_l10n=True, force_grouping=True)


def megabytes(size_bytes: float) -> str:
    """Bytes as megabytes with one decimal, in the language's decimal mark."""
    return number_format(round(size_bytes / 1e6, 1), decimal_pos=1, use_l10n=True)


def place(template: str, number: object, name: str | None = None) -> str:
    """A numbered place ("row 3"), with its own name when it has one ("feature 2 ('North')").

    `template` is already translated and holds %(number)s.
    """
    label = template % {"number": number}
    return f"{label} ('{name}')" if name else label


def listed(items: list[str], more_after: int = 8) -> str:
    """The first items, and how many more there are."""
    shown = ", ".join(items[:more_after])
    if len(items) <= more_after:
        return shown
    return _("%(shown)s and %(count)s more") % {"shown": shown, "count": len(items) - more_after}
