"""CSV waypoints with a header: lat/latitude, lon/lng/longitude, optional speed.

Excel in Europe writes ';' with decimal commas, other tools ',' or tabs, with
or without a BOM, CRLF or LF; all of them are read. Rows are counted as a
spreadsheet shows them (the header is row 1).
"""

import csv
import io
import re
from datetime import datetime

from .problems import FileProblem
from .text import decode
from .validate import RawRoute, Waypoint, parse_number

LAT_NAMES = {"lat", "latitude", "y_lat", "lat_deg"}
LON_NAMES = {"lon", "lng", "long", "longitude", "x_lon", "lon_deg"}
SPEED_NAMES = {"speed", "speed_m_s", "speed_ms", "speed_mps", "v"}


def read(data: bytes) -> RawRoute:
    text = decode(data)
    delimiter = _delimiter(text.splitlines()[0] if text else "")
    rows = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    header = [_column_name(h) for h in next(rows, [])]
    lat_at, lon_at, speed_at = _columns(header)
    points: list[Waypoint] = []
    for row_number, row in enumerate(rows, start=2):
        if not any(cell.strip() for cell in row):
            continue  # blank lines, often at the end
        points.append(_waypoint(row, row_number, lat_at, lon_at, speed_at, delimiter))
    return RawRoute(points)


def _column_name(header: str) -> str:
    """'Latitude (deg)', ' LAT ', 'Speed [m/s]' -> 'latitude', 'lat', 'speed'."""
    name = re.sub(r"[(\[].*?[)\]]", "", header).strip().lower()
    return re.sub(r"[\s-]+", "_", name)


def _delimiter(header_line: str) -> str:
    counts = {d: header_line.count(d) for d in (";", "\t", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def _columns(header: list[str]) -> tuple[int, int, int | None]:
    def find(names: set[str]) -> int | None:
        return next((i for i, h in enumerate(header) if h in names), None)

    lat_at, lon_at = find(LAT_NAMES), find(LON_NAMES)
    if lat_at is None or lon_at is None:
        raise FileProblem(
            "the header needs a latitude column (lat or latitude) and a longitude column "
            f"(lon, lng or longitude); it has: {', '.join(header) or 'nothing'}",
            "row 1",
        )
    return lat_at, lon_at, find(SPEED_NAMES)


def _waypoint(
    row: list[str], row_number: int, lat_at: int, lon_at: int, speed_at: int | None, delim: str
) -> Waypoint:
    where = f"row {row_number}"
    if len(row) <= max(lat_at, lon_at):
        raise FileProblem(
            f"the row has {len(row)} column(s); latitude and longitude missing", where
        )
    lat = parse_number(_decimal(row[lat_at], delim), "latitude", where)
    lon = parse_number(_decimal(row[lon_at], delim), "longitude", where)
    speed = None
    if speed_at is not None and speed_at < len(row) and row[speed_at].strip():
        speed = parse_number(_decimal(row[speed_at], delim), "speed", where)
        if speed < 0:
            raise FileProblem(f"speed {speed:g} m/s is negative", where)
    return Waypoint(lat, lon, speed, where)


def _decimal(cell: str, delimiter: str) -> str:
    # "60,8707" in a ';' file is a decimal comma, as European Excel writes it.
    return cell.replace(",", ".") if delimiter != "," else cell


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
