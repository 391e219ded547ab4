"""Hostile and broken files through the upload API (issue 16): a clear 400, within seconds.

Each case was a 500, a stall or gigabytes before. Times and memory of the
heavy cases are printed (run with -s to see them among the dots), never
asserted: the machine is shared.
"""

import io
import json
import random
import resource
import struct
import threading
import time
import zipfile

import pytest
import shapefile
from django.core.files.uploadedfile import SimpleUploadedFile

from tasks.models import Route

FIELDS = "/api/v1/farms/farm-a/fields/upload"
ROUTES = "/api/v1/farms/farm-a/routes/upload"
LAT, LON = 60.8707, 10.6108


def post(world, url: str, name: str, data: bytes, **form):
    upload = SimpleUploadedFile(name, data)
    return world.client(world.operator).post(url, {"file": upload, **form}, format="multipart")


def measured(capsys, what: str, call):
    """The call's answer; prints its time and how far the process's memory rose meanwhile.

    Memory is the resident set (GEOS's and Python's alike) sampled every 5 ms by a
    thread, so the call runs at full speed (tracemalloc would slow it tenfold).
    """
    before = _rss_bytes()
    peak = [before]
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.005):
            peak[0] = max(peak[0], _rss_bytes())

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    started = time.perf_counter()
    try:
        answer = call()
    finally:
        seconds = time.perf_counter() - started
        done.set()
        sampler.join()
    with capsys.disabled():
        grew = max(peak[0], _rss_bytes()) - before
        print(
            f"\n  {what}: {answer.status_code} in {seconds:.2f} s, "
            f"memory +{grew / 1e6:.0f} MB over {before / 1e6:.0f} MB"
        )
    return answer


def _rss_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * resource.getpagesize()


def squares_kml(count: int, one_placemark: bool, step_deg: float = 0.00001) -> bytes:
    """`count` squares of ~100 m, each shifted a little from the one before: all overlap."""

    def ring(i: int) -> str:
        x, y = LON + i * step_deg, LAT + i * step_deg / 2
        corners = [(x, y), (x + 0.002, y), (x + 0.002, y + 0.001), (x, y + 0.001), (x, y)]
        return " ".join(f"{a:.6f},{b:.6f}" for a, b in corners)

    polygons = [
        f"<Polygon><outerBoundaryIs><LinearRing><coordinates>{ring(i)}</coordinates>"
        "</LinearRing></outerBoundaryIs></Polygon>"
        for i in range(count)
    ]
    if one_placemark:
        many = "".join(polygons)
        body = f"<Placemark><name>Heap</name><MultiGeometry>{many}</MultiGeometry></Placemark>"
    else:
        body = "".join(f"<Placemark>{p}</Placemark>" for p in polygons)
    return f'<kml xmlns="http://www.opengis.net/kml/2.2"><Document>{body}</Document></kml>'.encode()


# --- Field geometry: bounded before any repair ------------------------------------------


def test_ten_thousand_overlapping_squares_as_placemarks_are_a_quick_400(world, capsys):
    data = squares_kml(10_000, one_placemark=False)
    assert len(data) > 2_000_000

    answer = measured(
        capsys,
        "10,000 overlapping placemarks (2.4 MB KML)",
        lambda: post(world, FIELDS, "heap.kml", data, preview="1"),
    )

    assert answer.status_code == 400
    assert (
        answer.json()["error"] == "the file has 10,000 fields; the most one file may hold is 1,000"
    )


def test_ten_thousand_overlapping_squares_as_one_field_are_a_quick_400(world, capsys):
    data = squares_kml(10_000, one_placemark=True)

    answer = measured(
        capsys,
        "10,000 overlapping polygons of one placemark",
        lambda: post(world, FIELDS, "heap.kml", data, preview="1"),
    )

    assert answer.status_code == 400
    assert answer.json() == {
        "error": "the field has 10,000 separate polygons; the most one field may have is 1,000",
        "where": "placemark 'Heap'",
    }


def test_a_thousand_polygons_all_over_each_other_are_refused_by_counting_the_overlaps(
    world, capsys
):
    data = squares_kml(1_000, one_placemark=True)

    answer = measured(
        capsys,
        "1,000 polygons overlapping each other",
        lambda: post(world, FIELDS, "heap.kml", data, preview="1"),
    )

    assert answer.status_code == 400
    assert answer.json()["error"].startswith(
        "more than 1,000 pairs of the field's polygons overlap"
    )
    assert answer.json()["where"] == "placemark 'Heap'"


def test_a_chain_of_900_polygons_each_overlapping_the_next_is_joined_quickly(world, capsys):
    # Squares 0.0015° apart overlap only their neighbours: 899 pairs, under the limits.
    data = squares_kml(900, one_placemark=True, step_deg=0.0015)

    answer = measured(
        capsys,
        "a chain of 900 overlapping polygons (accepted)",
        lambda: post(world, FIELDS, "chain.kml", data, preview="1"),
    )

    assert answer.status_code == 200, answer.json()
    [field] = answer.json()["fields"]
    assert field["boundary"]["type"] == "Polygon" and field["holes"] == 0
    assert any("and 896 more pairs overlap by" in w for w in field["warnings"])


def test_a_ring_that_zigzags_across_itself_is_refused_without_a_repair(world, capsys):
    # 20,000 corners zigzagging over a centre line: every stroke crosses the next-but-one.
    corners = [(LON + (i % 2) * 0.002, LAT + i * 0.000001) for i in range(20_000)]
    corners += [(LON + 0.001, LAT - 0.001), corners[0]]
    geometry = {"type": "Polygon", "coordinates": [[list(c) for c in corners]]}

    answer = measured(
        capsys,
        "a 20,000-corner ring crossing itself",
        lambda: post(world, FIELDS, "zigzag.geojson", json.dumps(geometry).encode(), preview="1"),
    )

    assert answer.status_code == 400
    assert "crosses itself" in answer.json()["error"]


# --- Archives ---------------------------------------------------------------------------


def kmz_of(member: bytes, name: str = "doc.kml", method: int = zipfile.ZIP_DEFLATED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", method, compresslevel=9) as archive:
        archive.writestr(name, member)
    return buffer.getvalue()


def big_kml(megabytes: int) -> bytes:
    line = b"10.610000,60.870000 " * 50 + b"\n"
    body = line * (megabytes * 1_000_000 // len(line))
    return (
        b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><LineString><coordinates>'
        + body
        + b"</coordinates></LineString></Placemark></kml>"
    )


def test_a_small_kmz_that_unpacks_to_54_mb_is_refused_by_its_declared_size(world, capsys):
    data = kmz_of(big_kml(54))
    assert len(data) < 400_000

    answer = measured(
        capsys,
        f"a {len(data) // 1000} KB KMZ of 54 MB of KML",
        lambda: post(world, ROUTES, "bomb.kmz", data),
    )

    assert answer.status_code == 400
    assert answer.json()["error"] == (
        "'doc.kml' in the zip file unpacks to more than 10.5 MB, the most one upload may hold"
    )


def test_a_kmz_whose_header_understates_its_size_is_refused_while_it_is_read(world, capsys):
    data = bytearray(kmz_of(big_kml(54)))
    # Say 1,000 bytes in both the local header and the central directory.
    for signature, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = data.find(signature)
        data[at + offset : at + offset + 4] = struct.pack("<I", 1000)

    answer = measured(
        capsys, "a KMZ lying about its size", lambda: post(world, ROUTES, "liar.kmz", bytes(data))
    )

    assert answer.status_code == 400
    assert answer.json()["error"].startswith("'doc.kml' in the zip file")


ROUTE_KML = (
    b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><LineString><coordinates>'
    b"10.6101,60.8701 10.6104,60.8703 10.6108,60.8705</coordinates></LineString></Placemark></kml>"
)


def corrupt_deflate() -> bytes:
    data = bytearray(kmz_of(ROUTE_KML * 20))
    start = data.find(b"doc.kml") + len("doc.kml")
    data[start + 10 : start + 30] = b"\xff" * 20
    return bytes(data)


def flagged(flag_bit: int = 0, method: int | None = None) -> bytes:
    data = bytearray(kmz_of(ROUTE_KML))
    local, central = data.find(b"PK\x03\x04"), data.find(b"PK\x01\x02")
    if flag_bit:
        data[local + 6] |= flag_bit
        data[central + 8] |= flag_bit
    if method is not None:
        data[local + 8 : local + 10] = struct.pack("<H", method)
        data[central + 10 : central + 12] = struct.pack("<H", method)
    return bytes(data)


@pytest.mark.parametrize(
    "case, data, said",
    [
        ("a corrupt deflate stream", corrupt_deflate(), "'doc.kml' in the zip file is damaged"),
        ("an encrypted member", flagged(flag_bit=1), "'doc.kml' in the zip file is encrypted"),
        ("compression method 99 (AES)", flagged(method=99), "method 99"),
        ("no zip at all past its magic", b"PK\x03\x04" + b"\x00" * 100, "the zip file is damaged"),
    ],
)
def test_a_damaged_kmz_is_a_400_saying_what_is_wrong(world, case, data, said):
    answer = post(world, ROUTES, "bad.kmz", data)

    assert answer.status_code == 400, case
    assert said in answer.json()["error"]


# --- Routes without waypoints -----------------------------------------------------------


@pytest.mark.parametrize(
    "name, data",
    [
        ("header.csv", b"lat,lon\r\n"),
        (
            "empty.kml",
            b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><LineString/></Placemark></kml>',
        ),
        ("empty.geojson", b'{"type": "LineString", "coordinates": []}'),
        (
            "camera.plan",
            json.dumps(
                {
                    "fileType": "Plan",
                    "mission": {
                        "items": [
                            {
                                "type": "SimpleItem",
                                "command": 2000,
                                "frame": 2,
                                "params": [0, 0, 1, 0, 0, 0, 0],
                            }
                        ]
                    },
                }
            ).encode(),
        ),
        ("home.waypoints", b"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t60.8707\t10.6108\t100\t1\n"),
    ],
)
def test_a_route_of_no_waypoints_is_a_400(world, name, data):
    answer = post(world, ROUTES, name, data)

    assert answer.status_code == 400
    assert answer.json()["error"] == "a route needs at least two waypoints; found 0"


# --- Oversized pieces of text formats ---------------------------------------------------


def test_a_csv_cell_of_over_128_kib_is_a_400_naming_its_row(world):
    data = b"lat,lon,note\n60.8701,10.6101,a\n60.8703,10.6104," + b"x" * 140_000 + b"\n"

    answer = post(world, ROUTES, "long.csv", data)

    assert answer.status_code == 400
    assert answer.json()["where"] == "row 3"
    assert "field larger than field limit" in answer.json()["error"]


@pytest.mark.parametrize("url", [ROUTES, FIELDS])
def test_json_nested_100k_deep_is_a_400(world, url):
    answer = post(world, url, "deep.geojson", b'{"type":' + b"[" * 100_000 + b"]" * 100_000 + b"}")

    assert answer.status_code == 400
    assert answer.json()["error"] == "the JSON is nested too deeply to be a map file"


def test_a_plan_integer_of_over_4300_digits_is_a_400(world):
    plan = (
        b'{"fileType":"Plan","mission":{"items":[{"type":"SimpleItem","command":'
        + b"1" * 5000
        + b"}]}}"
    )

    answer = post(world, ROUTES, "huge.plan", plan)

    assert answer.status_code == 400
    assert answer.json()["error"] == "the JSON has a number of over 4,300 digits"


# --- Shapefiles -------------------------------------------------------------------------


def shapefile_zip(shp: bytes, shx: bytes, dbf: bytes) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for suffix, part in (("shp", shp), ("shx", shx), ("dbf", dbf)):
            archive.writestr(f"f.{suffix}", part)
    return buffer.getvalue()


def good_shapefile() -> tuple[bytearray, bytes, bytes]:
    shp, shx, dbf = io.BytesIO(), io.BytesIO(), io.BytesIO()
    writer = shapefile.Writer(shp=shp, shx=shx, dbf=dbf, shapeType=shapefile.POLYGON)
    writer.field("NAME", "C", 20)
    ring = [
        (LON, LAT),
        (LON, LAT + 0.001),
        (LON + 0.002, LAT + 0.001),
        (LON + 0.002, LAT),
        (LON, LAT),
    ]
    writer.poly([ring])
    writer.record("Good")
    writer.close()
    return bytearray(shp.getvalue()), shx.getvalue(), dbf.getvalue()


@pytest.mark.parametrize("seed", range(12))
def test_a_shapefile_with_a_random_polygon_record_is_a_400_or_a_field_never_a_500(world, seed):
    shp, shx, dbf = good_shapefile()
    noise = random.Random(seed).randbytes(len(shp) - 108)  # all but the headers
    shp[108:] = noise

    answer = post(world, FIELDS, "random.zip", shapefile_zip(bytes(shp), shx, dbf), preview="1")

    assert answer.status_code in (200, 400)
    if answer.status_code == 400:
        assert answer.json()["error"]


def test_a_shapefile_record_claiming_two_billion_parts_names_the_record(world):
    shp, shx, dbf = good_shapefile()
    shp[100 + 8 + 36 : 100 + 8 + 40] = struct.pack("<i", 2**31 - 1)  # numParts

    answer = post(world, FIELDS, "parts.zip", shapefile_zip(bytes(shp), shx, dbf), preview="1")

    assert answer.status_code == 400
    assert answer.json()["where"] == "record 1"


# --- XML entities -----------------------------------------------------------------------


def gpx_with(doctype: str, name: str) -> bytes:
    return (
        f'<?xml version="1.0"?>{doctype}<gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1">'
        f"<rte><name>{name}</name>"
        '<rtept lat="60.8701" lon="10.6101"/><rtept lat="60.8703" lon="10.6104"/></rte></gpx>'
    ).encode()


@pytest.mark.parametrize(
    "case, doctype, name",
    [
        ("an internal entity in a name", '<!DOCTYPE gpx [<!ENTITY farm "Evil Farm">]>', "&farm;"),
        ("XXE", '<!DOCTYPE gpx [<!ENTITY secret SYSTEM "file:///etc/passwd">]>', "&secret;"),
        (
            "billion laughs",
            '<!DOCTYPE gpx [<!ENTITY a "lol"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
            '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">'
            '<!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>',
            "&d;",
        ),
    ],
)
def test_gpx_entities_are_refused_and_never_expanded_into_names(world, case, doctype, name):
    before = Route.objects.count()

    answer = post(world, ROUTES, "e.gpx", gpx_with(doctype, name))

    assert answer.status_code == 400, case
    assert "declares XML entities" in answer.json()["error"]
    assert Route.objects.count() == before


def test_a_doctype_without_entities_is_still_read(world):
    answer = post(world, ROUTES, "ok.gpx", gpx_with("<!DOCTYPE gpx>", "Plain"), preview="1")

    assert answer.status_code == 200
    assert answer.json()["waypoints"] == 2
