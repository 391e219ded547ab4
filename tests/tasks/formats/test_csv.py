import pytest

from tasks.formats import FileProblem, read_route

A, B, C = (60.8701, 10.6101), (60.8703, 10.6104), (60.8705, 10.6108)


def test_it_reads_european_excel_with_bom_crlf_semicolons_and_decimal_commas(file_bytes):
    data = file_bytes("route_excel_semicolon.csv")
    assert data.startswith(b"\xef\xbb\xbf") and b"\r\n" in data

    route = read_route(data, "route_excel_semicolon.csv")

    assert route.format == "csv"
    assert route.points[:3] == [A, B, C]
    assert route.speeds == [1.5, 1.5, 2.0, 2.0]


def test_it_drops_a_repeated_row_and_says_which(file_bytes):
    route = read_route(file_bytes("route_excel_semicolon.csv"))

    assert len(route.points) == 4
    assert route.warnings == ["1 repeated point(s) dropped (row 4)"]


def test_it_reads_tab_separated_lat_lng_with_extra_columns(file_bytes):
    route = read_route(file_bytes("route_tabs.csv"), "route_tabs.csv")

    assert route.points == [A, B, C]
    assert route.speeds is None
    assert route.places == ["row 2", "row 3", "row 4"]


def test_it_keeps_a_blank_speed_as_unknown_and_skips_blank_lines(file_bytes):
    route = read_route(file_bytes("route_comma.csv"))

    assert route.points == [A, B, C]
    assert route.speeds == [1.2, None, 1.8]


def test_a_header_without_longitude_is_refused_at_row_1():
    with pytest.raises(FileProblem) as caught:
        read_route(b"lat,east\n60.87,10.61\n60.88,10.61\n")

    assert caught.value.where == "row 1"
    assert "longitude column" in caught.value.message


def test_a_word_where_a_number_belongs_names_its_row():
    with pytest.raises(FileProblem) as caught:
        read_route(b"lat,lon\n60.8701,10.6101\n60.8703,north\n")

    assert str(caught.value) == "row 3: longitude 'north' is not a number"


def test_a_negative_speed_is_refused():
    with pytest.raises(FileProblem, match="row 2: speed -1 m/s is negative"):
        read_route(b"lat,lon,speed\n60.8701,10.6101,-1\n60.8703,10.6104,1\n")


def test_headers_with_units_in_brackets_are_understood(file_bytes):
    route = read_route(file_bytes("route_units.csv"), "survey export.csv")

    assert route.points == [A, B, C]
    assert route.speeds == [1.1, 1.2, 1.3]
