"""GPX 1.0/1.1 through gpxpy: routes first, then tracks, then bare waypoints.

A GPX file often holds several of these (a GNSS logger's track plus the
waypoints marked on it); the first route wins because it is what someone
planned, a track is what someone drove, waypoints are the last resort.
"""

import gpxpy
import gpxpy.gpx

from .problems import FileProblem
from .validate import RawRoute, Waypoint


def read(data: bytes) -> RawRoute:
    try:
        gpx = gpxpy.parse(data.removeprefix(b"\xef\xbb\xbf").decode("utf-8", errors="replace"))
    except gpxpy.gpx.GPXException as problem:
        raise FileProblem(f"the GPX file cannot be read ({problem})") from None
    for choose in (_from_routes, _from_tracks, _from_waypoints):
        found = choose(gpx)
        if found is not None:
            return found
    raise FileProblem("the GPX file has no route, track or waypoints")


def _from_routes(gpx: gpxpy.gpx.GPX) -> RawRoute | None:
    routes = [r for r in gpx.routes if r.points]
    if not routes:
        return None
    label = _label("route", 1, routes[0].name)
    points = [_point(p, f"{label}, point {i}") for i, p in enumerate(routes[0].points, start=1)]
    warnings = [f"the file has {len(routes)} routes; the first is used"] if len(routes) > 1 else []
    return RawRoute(points, warnings + _ignored(gpx, "route"), routes[0].name)


def _from_tracks(gpx: gpxpy.gpx.GPX) -> RawRoute | None:
    tracks = [t for t in gpx.tracks if any(s.points for s in t.segments)]
    if not tracks:
        return None
    track = tracks[0]
    points = []
    for s, segment in enumerate(track.segments, start=1):
        label = f"{_label('track', 1, track.name)}, segment {s}"
        points += [_point(p, f"{label}, point {i}") for i, p in enumerate(segment.points, start=1)]
    warnings = [f"the file has {len(tracks)} tracks; the first is used"] if len(tracks) > 1 else []
    if len(track.segments) > 1:
        warnings.append(f"the track's {len(track.segments)} segments are joined into one route")
    return RawRoute(points, warnings + _ignored(gpx, "track"), track.name)


def _from_waypoints(gpx: gpxpy.gpx.GPX) -> RawRoute | None:
    if not gpx.waypoints:
        return None
    points = [
        _point(p, _label("waypoint", i, p.name)) for i, p in enumerate(gpx.waypoints, start=1)
    ]
    return RawRoute(points, [], gpx.name)


def _ignored(gpx: gpxpy.gpx.GPX, used: str) -> list[str]:
    if gpx.waypoints:
        return [f"{len(gpx.waypoints)} separate waypoint(s) ignored; the {used} is used"]
    return []


def _label(kind: str, number: int, name: str | None) -> str:
    return f"{kind} {number} ('{name}')" if name else f"{kind} {number}"


def _point(p: gpxpy.gpx.GPXRoutePoint | gpxpy.gpx.GPXTrackPoint, where: str) -> Waypoint:
    speed = getattr(p, "speed", None)
    return Waypoint(float(p.latitude), float(p.longitude), speed, where)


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
        route = gpxpy.gpx.GPXRoute(name=name)
        route.points = [gpxpy.gpx.GPXRoutePoint(lat, lon, name=None) for lat, lon in points]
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
        for point, speed in zip(segment.points, speeds or [], strict=False):
            point.speed = speed
    return gpx.to_xml(version=gpx.version or "1.1").encode("utf-8")
