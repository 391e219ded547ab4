"""Which format a file is, from its content (the name only breaks ties).

Farmers rename files, tools save KML as .xml and GeoJSON as .json, and a
Mission Planner file is a .txt or a .waypoints; so the bytes decide.
"""

from django.utils.translation import gettext as _
from lxml import etree

from .geojson_format import load_json
from .problems import FileProblem
from .validate import Limits
from .xml import parse_xml
from .zipped import open_zip

ZIP_MAGIC = b"PK\x03\x04"


def sniff(data: bytes, filename: str = "", limits: Limits | None = None) -> str:
    """One of csv, geojson, gpx, kml, kmz, qgc-wpl, qgc-plan, isoxml, shapefile."""
    if data.startswith(ZIP_MAGIC):
        return _sniff_zip(data, limits)
    text = data[:4096].decode("utf-8-sig", errors="replace").lstrip()
    if text.startswith("QGC WPL"):
        return "qgc-wpl"
    if text.startswith("{") or text.startswith("["):
        return _sniff_json(data)
    if text.startswith("<"):
        return _sniff_xml(data)
    if _looks_like_csv(text, filename):
        return "csv"
    known = _(
        "(CSV with a lat/lon header, GeoJSON, GPX, KML/KMZ, QGC WPL 110, QGroundControl .plan,"
        " ISOXML TASKDATA.XML, zipped shapefile)"
    )
    if filename:
        unknown = _("'%(name)s' is not a file kind the product knows") % {"name": filename}
    else:
        unknown = _("the file is not a file kind the product knows")
    raise FileProblem(f"{unknown} {known}")


def _sniff_zip(data: bytes, limits: Limits | None) -> str:
    names = [n.lower() for n in open_zip(data, limits).names()]
    if any(n.endswith(".kml") for n in names):
        return "kmz"
    if any(n.endswith(".shp") for n in names):
        return "shapefile"
    if any(n.replace("\\", "/").rsplit("/", 1)[-1] == "taskdata.xml" for n in names):
        return "isoxml"
    raise FileProblem(
        _("the zip file holds no KML, shapefile (.shp) or TASKDATA.XML; it holds: %(names)s")
        % {"names": ", ".join(names[:8]) or _("nothing")}
    )


def _sniff_json(data: bytes) -> str:
    document = load_json(data)
    if isinstance(document, dict) and document.get("fileType") == "Plan":
        return "qgc-plan"
    if isinstance(document, dict) and isinstance(document.get("type"), str):
        return "geojson"
    if isinstance(document, dict) and (
        "geometryType" in document or "spatialReference" in document
    ):
        raise FileProblem(
            _(
                "this is an ArcGIS (Esri) JSON file, not GeoJSON; export the layer as GeoJSON, "
                "KML or a zipped shapefile"
            )
        )
    raise FileProblem(_("the JSON file is neither GeoJSON nor a QGroundControl .plan mission"))


def _sniff_xml(data: bytes) -> str:
    root = parse_xml(data).getroot()
    tag = etree.QName(root).localname.lower()
    kinds = {"gpx": "gpx", "kml": "kml", "iso11783_taskdata": "isoxml"}
    if tag in kinds:
        return kinds[tag]
    if tag == "xfc":
        raise FileProblem(
            _(
                "this is one of ISOXML's external files (XFC); upload the TASKDATA.XML with "
                "the files beside it, or the TASKDATA folder zipped"
            )
        )
    raise FileProblem(
        _("the XML file's root element <%(tag)s> is not GPX, KML or ISOXML") % {"tag": tag}
    )


def _looks_like_csv(text: str, filename: str) -> bool:
    lines = text.splitlines()
    header = lines[0].lower() if lines else ""
    if header.startswith("sep=") and len(lines) > 1:
        header = lines[1].lower()
    if not any(d in header for d in ",;\t"):
        return False
    # The reader explains a header without both columns better than "unknown file".
    named = filename.lower().endswith((".csv", ".tsv", ".txt"))
    return named or any(word in header for word in ("lat", "lon", "lng", "bredde", "breite"))
