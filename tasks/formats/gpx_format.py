"""GPX 1.0/1.1: every route and every track is a line on offer, else the loose waypoints.

A GPX file often holds several of these (a GNSS logger's track plus the
waypoints marked on it); routes come first because they are what someone
planned, tracks are what someone drove, waypoints are the last resort.
Read with the shared safe XML parser by local names, so GPX 1.0 and 1.1
and files without a namespace all work; speeds are GPX 1.0's <speed> (also
found in 1.1 files) or a "speed" extension (Garmin's TrackPointExtension
v2, OsmAnd, and our own export). Written with gpxpy.
"""

import xml.etree.ElementTree as ET

import gpxpy
import gpxpy.gpx
from django.utils.translation import gettext as _
from django.utils.translation import gettext_noop
from lxml import etree

from .problems import FileProblem, place
from .validate import RawRoute, RouteFile, Upload, Waypoint, negative_speed, parse_number
from .xml import children, local, parse_xml

# Garmin's TrackPointExtension v2 has <speed> in m/s; readers that know it show it.
SPEED_NS = "http://www.garmin.com/xmlschemas/TrackPointExtension/v2"


def read(upload: Upload) -> RouteFile:
    root = parse_xml(upload.data).getroot()
    routes = [_route(r, n) for n, r in enumerate(children(root, "rte"), start=1)]
    tracks = [_track(t, n) for n, t in enumerate(children(root, "trk"), start=1)]
    lines = [r for r in routes + tracks if r.points]
    waypoints = children(root, "wpt")
    if lines:
        ignored = _("%(count)s separate waypoint(s) ignored; the file's lines are used") % {
            "count": len(waypoints)
        }
        return RouteFile(lines, [ignored] if waypoints else [])
    if waypoints:
        waypoint_at = _("waypoint %(number)s")
        points = [_point(w, _label(waypoint_at, i, w)) for i, w in enumerate(waypoints, start=1)]
        return RouteFile([RawRoute(points, name=_metadata_name(root))])
    raise FileProblem(_("the GPX file has no route, track or waypoints"))


def _route(rte: etree._Element, number: int) -> RawRoute:
    label = _label(_("route %(number)s"), number, rte)
    point_at = _("point %(number)s")
    points = [
        _point(p, f"{label}, {place(point_at, i)}")
        for i, p in enumerate(children(rte, "rtept"), start=1)
    ]
    return RawRoute(points, [], _name(rte), label)


def _track(trk: etree._Element, number: int) -> RawRoute:
    label = _label(_("track %(number)s"), number, trk)
    segments = [s for s in children(trk, "trkseg") if children(s, "trkpt")]
    segment_at, point_at = _("segment %(number)s"), _("point %(number)s")
    points = [
        _point(p, f"{label}, {place(segment_at, s)}, {place(point_at, i)}")
        for s, segment in enumerate(segments, start=1)
        for i, p in enumerate(children(segment, "trkpt"), start=1)
    ]
    warnings = []
    if len(segments) > 1:
        warnings.append(
            _("the %(count)s segments of %(where)s are joined into one route")
            % {"count": len(segments), "where": label}
        )
    return RawRoute(points, warnings, _name(trk), label)


def _name(element: etree._Element) -> str | None:
    names = children(element, "name")
    text = (names[0].text or "").strip() if names else ""
    return text or None


def _metadata_name(root: etree._Element) -> str | None:
    metadata = children(root, "metadata")
    return _name(metadata[0]) if metadata else _name(root)  # 1.1 puts it in metadata, 1.0 not


def _label(template: str, number: int, element: etree._Element) -> str:
    return place(template, number, _name(element))


def _point(element: etree._Element, where: str) -> Waypoint:
    lat = parse_number(element.get("lat"), gettext_noop("latitude (lat)"), where)
    lon = parse_number(element.get("lon"), gettext_noop("longitude (lon)"), where)
    return Waypoint(lat, lon, _speed(element, where), where)


def _speed(element: etree._Element, where: str) -> float | None:
    found = children(element, "speed")
    for extensions in children(element, "extensions"):
        found += [e for e in extensions.iter() if isinstance(e.tag, str) and local(e) == "speed"]
    text = next(((e.text or "").strip() for e in found if (e.text or "").strip()), "")
    if not text:
        return None
    speed = parse_number(text, gettext_noop("speed"), where)
    if speed < 0:
        raise negative_speed(speed, where)
    return speed


def write(
    points: list[tuple[float, float]],
    speeds: list[float | None] | None,
    name: str,
    times: list | None = None,
) -> bytes:
    """A GPX route; with times (a recorded drive) a track, as GPX means it."""
    gpx = gpxpy.gpx.GPX()
    gpx.creator = "Farm fleet manager"
    if times is None:
        gpx.nsmap["gpxtpx"] = SPEED_NS
        route = gpxpy.gpx.GPXRoute(name=name)
        route.points = [gpxpy.gpx.GPXRoutePoint(lat, lon, name=None) for lat, lon in points]
        for point, speed in zip(route.points, speeds or [], strict=False):
            if speed is not None:
                point.extensions.append(_speed_extension(speed))
        gpx.routes.append(route)
    else:
        track = gpxpy.gpx.GPXTrack(name=name)
        segment = gpxpy.gpx.GPXTrackSegment()
        segment.points = [
            gpxpy.gpx.GPXTrackPoint(lat, lon, time=t)
            for (lat, lon), t in zip(points, times, strict=True)
        ]
        track.segments.append(segment)
        gpx.tracks.append(track)
        # GPX 1.0 has <speed> on track points; 1.1 dropped it.
        gpx.version = "1.0"
        for track_point, speed in zip(segment.points, speeds or [], strict=False):
            track_point.speed = speed
    return gpx.to_xml(version=gpx.version or "1.1").encode("utf-8")


def _speed_extension(speed: float) -> ET.Element:
    # GPX 1.1 route points have no speed; this is where Garmin's tools keep it.
    extension = ET.Element(f"{{{SPEED_NS}}}TrackPointExtension")
    ET.SubElement(extension, f"{{{SPEED_NS}}}speed").text = repr(speed)
    return extension
