"""Which format a file is, from its content (the name only breaks ties).

Farmers rename files, tools save KML as .xml and GeoJSON as .json, and a
Mission Planner file is a .txt or a .waypoints; so the bytes decide.
"""

import json

from lxml import etree

from .problems import FileProblem
from .xml import parse_xml
from .zipped import open_zip

ZIP_MAGIC = b"PK\x03\x04"


def sniff(data: bytes, filename: str = "") -> str:
    """One of csv, geojson, gpx, kml, kmz, qgc-wpl, qgc-plan, isoxml, shapefile."""
    if data.startswith(ZIP_MAGIC):
        return _sniff_zip(data)
    text = data[:4096].decode("utf-8-sig", errors="replace").lstrip()
    if text.startswith("QGC WPL"):
        return "qgc-wpl"
    if text.startswith("{") or text.startswith("["):
        return _sniff_json(data)
    if text.startswith("<"):
        return _sniff_xml(data)
    if _looks_like_csv(text, filename):
        return "csv"
    raise FileProblem(f"{_named(filename)}is not a file kind the product knows" + _KNOWN)


_KNOWN = (
    " (CSV with a lat/lon header, GeoJSON, GPX, KML/KMZ, QGC WPL 110, QGroundControl .plan,"
    " ISOXML TASKDATA.XML, zipped shapefile)"
)


def _named(filename: str) -> str:
    return f"'{filename}' " if filename else "the file "


def _sniff_zip(data: bytes) -> str:
    names = [n.lower() for n in open_zip(data).namelist()]
    if any(n.endswith(".kml") for n in names):
        return "kmz"
    if any(n.endswith(".shp") for n in names):
        return "shapefile"
    if any(n.rsplit("/", 1)[-1] == "taskdata.xml" for n in names):
        return "isoxml"
    raise FileProblem(
        "the zip file holds no KML, shapefile (.shp) or TASKDATA.XML; "
        f"it holds: {', '.join(names[:8]) or 'nothing'}"
    )


def _sniff_json(data: bytes) -> str:
    try:
        document = json.loads(data.decode("utf-8-sig"))
    except (UnicodeDecodeError, json.JSONDecodeError) as problem:
        where = f"line {problem.lineno}" if isinstance(problem, json.JSONDecodeError) else ""
        raise FileProblem(f"the file is not valid JSON ({_reason(problem)})", where) from None
    if isinstance(document, dict) and document.get("fileType") == "Plan":
        return "qgc-plan"
    if isinstance(document, dict) and isinstance(document.get("type"), str):
        return "geojson"
    raise FileProblem("the JSON file is neither GeoJSON nor a QGroundControl .plan mission")


def _reason(problem: Exception) -> str:
    return problem.msg if isinstance(problem, json.JSONDecodeError) else str(problem)


def _sniff_xml(data: bytes) -> str:
    root = parse_xml(data).getroot()
    tag = etree.QName(root).localname.lower()
    kinds = {"gpx": "gpx", "kml": "kml", "iso11783_taskdata": "isoxml"}
    if tag in kinds:
        return kinds[tag]
    raise FileProblem(f"the XML file's root element <{tag}> is not GPX, KML or ISOXML")


def _looks_like_csv(text: str, filename: str) -> bool:
    header = text.splitlines()[0].lower() if text else ""
    if not any(d in header for d in ",;\t"):
        return False
    # The reader explains a header without both columns better than "unknown file".
    named = filename.lower().endswith((".csv", ".tsv", ".txt"))
    return named or any(word in header for word in ("lat", "lon", "lng"))
