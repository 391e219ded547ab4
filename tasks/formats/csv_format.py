"""CSV waypoints with a header naming the latitude, longitude and (optionally) speed columns.

Excel in Europe writes ';' with decimal commas (and sometimes a "sep=;"
line first), other tools ',' or tabs, with or without a BOM, CRLF or LF;
all of them are read. Column names are understood in English, Norwegian,
Swedish, Danish, German and French, with units in brackets or as a suffix
("Speed (km/h)", "hastighet_kmt"). Rows are counted as a spreadsheet shows
them (the header is row 1).
"""

import csv
import io
import re
from datetime import datetime

from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop

from .problems import FileProblem, place
from .text import decode
from .validate import RawRoute, RouteFile, Upload, Waypoint, negative_speed, parse_number

LAT_NAMES = {
    "lat", "latitude", "y_lat", "latitud", "breddegrad", "breitengrad", "breite", "geo_breite",
}  # fmt: skip
LON_NAMES = {
    "lon", "lng", "long", "longitude", "x_lon", "longitud", "lengdegrad", "laengdegrad",
    "længdegrad", "langdegrad", "längengrad", "laengengrad", "laenge", "länge", "geo_laenge",
}  # fmt: skip
SPEED_NAMES = {
    "speed", "speed_m_s", "v", "velocity", "hastighet", "hastighed", "fart", "geschwindigkeit",
    "vitesse",
}  # fmt: skip
# Words after a column's name that only say what it is in: "lat_wgs84", "lon_deg".
QUALIFIERS = {"wgs84", "deg", "dd", "degrees", "decimal", "grader", "grad", "grades"}
# Speed units to m/s; "km/t" is Norwegian and Danish for km/h ("time" = hour).
SPEED_UNITS = {
    "": 1.0, "m/s": 1.0, "ms": 1.0, "mps": 1.0, "m_s": 1.0,
    "km/h": 1 / 3.6, "kmh": 1 / 3.6, "kph": 1 / 3.6, "km/t": 1 / 3.6, "kmt": 1 / 3.6,
    "km_h": 1 / 3.6, "km/hr": 1 / 3.6,
    "kn": 0.514444, "kt": 0.514444, "knot": 0.514444, "knots": 0.514444, "knop": 0.514444,
    "mph": 0.44704,
}  # fmt: skip


def read(upload: Upload) -> RouteFile:
    lines = decode(upload.data).splitlines(keepends=True)
    delimiter, lines = _excel_separator(lines)
    header_line = next((line for line in lines if line.strip()), "")
    delimiter = delimiter or _delimiter(header_line)
    rows = csv.reader(io.StringIO("".join(lines), newline=""), delimiter=delimiter)
    raw_header = _next_row(rows)
    columns = _columns([_column(h, i == 0) for i, h in enumerate(raw_header)], raw_header)
    points: list[Waypoint] = []
    blank: list[str] = []
    row_at = _("row %(number)s")  # translated once, not once a row
    for row_number, row in _rows(rows):
        if not any(cell.strip() for cell in row):
            continue  # blank lines, often at the end
        where = place(row_at, row_number)
        point = _waypoint(row, where, columns, delimiter)
        if point is None:
            blank.append(where)
        else:
            points.append(point)
    warnings = [_skipped(blank)] if blank else []
    return RouteFile([RawRoute(points, warnings)])


def _excel_separator(lines: list[str]) -> tuple[str | None, list[str]]:
    # Excel's own hint, written when it saves for another locale: "sep=;".
    first = lines[0].strip() if lines else ""
    if first.lower().startswith("sep=") and len(first) == 5:
        return first[4], lines[1:]
    return None, lines


def _delimiter(header_line: str) -> str:
    counts = {d: header_line.count(d) for d in (";", "\t", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def _next_row(rows) -> list[str]:
    try:
        return next(rows, [])
    except csv.Error as problem:
        raise FileProblem(
            _("the header cannot be read (%(reason)s)") % {"reason": problem}, _header()
        ) from None


def _rows(rows):
    """(row number, cells) as a spreadsheet counts them, a broken row named."""
    while True:
        try:
            row = next(rows)
        except StopIteration:
            return
        except csv.Error as problem:
            # csv refuses cells over 128 KiB and NUL bytes; say where.
            raise FileProblem(
                _("the row cannot be read (%(reason)s)") % {"reason": problem},
                place(_("row %(number)s"), rows.line_num),
            ) from None
        yield rows.line_num, row


class _Column:
    def __init__(self, name: str, unit: str) -> None:
        self.name, self.unit = name, unit


def _column(header: str, first: bool) -> _Column:
    """'Latitude (deg)', ' LAT ', 'Speed [km/h]', 'hastighet_kmt' -> name and unit."""
    text = header.strip().lstrip("\ufeff")
    if first:
        text = text.lstrip("#").strip()  # "#time,latitude,..." (OpenTracks)
    units = re.findall(r"[(\[](.*?)[)\]]", text)
    name = re.sub(r"[(\[].*?[)\]]", "", text).strip().lower()
    name = re.sub(r"[\s\-.]+", "_", name).strip("_")
    words = name.split("_")
    while len(words) > 1 and words[-1] in QUALIFIERS | set(SPEED_UNITS):
        if words[-1] in SPEED_UNITS and not units:
            units = [words[-1]]
        words.pop()
    return _Column("_".join(words), units[0].strip().lower() if units else "")


class _Columns:
    def __init__(self, lat: int, lon: int, speed: int | None, speed_factor: float) -> None:
        self.lat, self.lon, self.speed, self.speed_factor = lat, lon, speed, speed_factor


def _columns(header: list[_Column], raw: list[str]) -> _Columns:
    def find(names: set[str]) -> int | None:
        return next((i for i, h in enumerate(header) if h.name in names), None)

    lat_at, lon_at = find(LAT_NAMES), find(LON_NAMES)
    if lat_at is None and lon_at is None:  # QGIS "Export as CSV" with GEOMETRY=AS_XY
        lat_at, lon_at = find({"y"}), find({"x"})
    if lat_at is None or lon_at is None:
        shown = ", ".join(h.strip() for h in raw[:12] if h.strip()) or _("nothing")
        raise FileProblem(
            _(
                "the header needs a latitude column (lat, latitude, breddegrad, Breite, ...) "
                "and a longitude column (lon, lng, longitude, lengdegrad, Länge, ...); "
                "it has: %(columns)s"
            )
            % {"columns": shown},
            _header(),
        )
    speed_at = find(SPEED_NAMES)
    factor = 1.0
    if speed_at is not None:
        unit = header[speed_at].unit.replace(" ", "")
        if unit not in SPEED_UNITS:
            raise FileProblem(
                _(
                    "the speed column '%(column)s' is in %(unit)s, a unit the product "
                    "does not know; use m/s, km/h, knots or mph"
                )
                % {"column": raw[speed_at].strip(), "unit": repr(unit)},
                _header(),
            )
        factor = SPEED_UNITS[unit]
    return _Columns(lat_at, lon_at, speed_at, factor)


def _waypoint(row: list[str], where: str, at: _Columns, delim: str) -> Waypoint | None:
    if len(row) <= max(at.lat, at.lon):
        raise FileProblem(
            _("the row has %(count)s column(s); latitude and longitude missing")
            % {"count": len(row)},
            where,
        )
    lat_cell, lon_cell = row[at.lat].strip(), row[at.lon].strip()
    if not lat_cell and not lon_cell:
        return None  # a marker row (pause, segment start) with no position
    lat = parse_number(_decimal(lat_cell, delim), gettext_noop("latitude"), where)
    lon = parse_number(_decimal(lon_cell, delim), gettext_noop("longitude"), where)
    speed = None
    if at.speed is not None and at.speed < len(row) and row[at.speed].strip():
        cell = _decimal(row[at.speed], delim)
        speed = parse_number(cell, gettext_noop("speed"), where) * at.speed_factor
        if speed < 0:
            raise negative_speed(speed, where)
    return Waypoint(lat, lon, speed, where)


def _header() -> str:
    return place(_("row %(number)s"), 1)


def _decimal(cell: str, delimiter: str) -> str:
    # "60,8707" in a ';' or tab file is a decimal comma, as European Excel writes
    # it; in a ',' file such a cell must have been quoted, and means the same.
    cell = cell.strip()
    if cell.count(",") == 1 and "." not in cell:
        return cell.replace(",", ".")
    return cell


def _skipped(rows: list[str]) -> str:
    shown = ", ".join(rows[:5]) + (", ..." if len(rows) > 5 else "")
    return _("%(count)s row(s) without a position skipped (%(rows)s)") % {
        "count": len(rows),
        "rows": shown,
    }


def write(
    points: list[tuple[float, float]],
    speeds: list[float | None] | None,
    times: list[datetime] | None = None,
) -> bytes:
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\r\n")
    writer.writerow(["lat", "lon"] + (["speed"] if speeds else []) + (["time"] if times else []))
    for i, (lat, lon) in enumerate(points):
        row = [repr(lat), repr(lon)]
        if speeds:
            row.append("" if speeds[i] is None else repr(speeds[i]))
        if times:
            row.append(times[i].isoformat())
        writer.writerow(row)
    return out.getvalue().encode("utf-8")
