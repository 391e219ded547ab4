import io
import zipfile

import pytest

from tasks.formats import FileProblem, read_field, read_route


def test_a_taskdata_ab_line_is_a_route(file_bytes):
    route = read_route(file_bytes("TASKDATA.XML"), "TASKDATA.XML")

    assert route.format == "isoxml"
    assert route.points == [(60.8701, 10.6101), (60.8719, 10.6101)]
    assert route.places[0] == "partfield 'Barley north', guidance pattern 'AB 1', point 1"


def test_a_partfield_boundary_keeps_its_hole_and_name(file_bytes):
    field = read_field(file_bytes("TASKDATA.XML"))

    assert field.format == "isoxml"
    assert field.name == "Barley north"
    assert len(field.boundary.interiors) == 1
    assert field.area_ha == pytest.approx(5.96, abs=0.02)


def test_a_zipped_taskdata_folder_is_read(file_bytes):
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("TASKDATA/TASKDATA.XML", file_bytes("TASKDATA.XML"))

    assert read_field(buffer.getvalue(), "taskdata.zip").format == "isoxml"


def test_taskdata_without_guidance_lines_says_so():
    xml = b'<ISO11783_TaskData VersionMajor="4"><PFD A="PFD1" C="Empty"/></ISO11783_TaskData>'
    with pytest.raises(FileProblem, match="no guidance lines"):
        read_route(xml)


def test_a_point_without_longitude_names_the_partfield_and_point():
    xml = (
        b'<ISO11783_TaskData VersionMajor="3"><PFD A="PFD1" C="South">'
        b'<LSG A="5"><PNT A="6" C="60.87" D="10.61"/><PNT A="7" C="60.88"/></LSG>'
        b"</PFD></ISO11783_TaskData>"
    )
    with pytest.raises(FileProblem) as caught:
        read_route(xml)

    assert caught.value.where == "partfield 'South', guidance line 1, point 2"
