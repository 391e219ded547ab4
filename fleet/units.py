"""The farmer's units, in the page's language: one helper for every server-rendered figure.

Speeds in km/h, lengths rounded to what matters (0.1 m near a vehicle, whole metres
beyond 10 m, kilometres beyond 10 km), areas in hectares, shares in percent; the
decimal mark is the language's own (a comma in Norwegian). The browser's twin is
static/js/format.js: the two must say the same thing the same way.
"""

from django.utils.formats import number_format

NEAR_M = 10.0
FAR_M = 10_000.0


def number(value: float, digits: int = 0) -> str:
    """`value` with `digits` decimals and the active language's decimal mark."""
    return number_format(round(float(value), digits), decimal_pos=digits, use_l10n=True)


def speed(mps: float | None) -> str:
    """A speed given in m/s (the wire's unit), shown in km/h."""
    return "–" if mps is None else f"{number(mps * 3.6, 1)} km/h"


def distance(metres: float | None) -> str:
    if metres is None:
        return "–"
    size = abs(metres)
    if size < NEAR_M:
        return f"{number(metres, 1)} m"
    if size < FAR_M:
        return f"{number(metres, 0)} m"
    return f"{number(metres / 1000, 1)} km"


def area(hectares: float | None) -> str:
    if hectares is None:
        return "–"
    return f"{number(hectares, 2 if abs(hectares) < 1 else 1)} ha"


def percent(value: float | None) -> str:
    """A percentage given as 0–100 (battery, progress)."""
    return "–" if value is None else f"{number(value, 0)} %"
