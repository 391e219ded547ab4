"""Hostile query parameters and path ids on the farmer API: a 400 that names the
parameter, a clamp, or a 404, for every list, filter and id; never a 500 (the suite's
no_server_errors fixture fails any test that meets one)."""

import pytest

from tasks import services

LISTS = ["farms", "fields", "places", "vehicles", "events", "routes", "tasks"]
HUGE = "9223372036854775808"  # one past the largest 64-bit integer
MAX_LIMIT = 1000


def get(world, path: str, **params):
    return world.client(world.owner).get(path, params)


@pytest.mark.parametrize("listing", LISTS)
@pytest.mark.parametrize("limit", [HUGE, "1" + "0" * 30, "100000"])
def test_a_huge_limit_is_clamped(world, listing, limit):
    answer = get(world, f"/api/v1/{listing}/", limit=limit)
    assert answer.status_code == 200
    assert len(answer.json()["results"]) <= MAX_LIMIT


@pytest.mark.parametrize("listing", LISTS)
@pytest.mark.parametrize("name", ["limit", "offset"])
@pytest.mark.parametrize("value", ["-1", "abc", "1.5", "1e3", "\x00", "٣"])
def test_a_limit_or_offset_that_is_not_a_whole_number_is_a_400_naming_it(
    world, listing, name, value
):
    answer = get(world, f"/api/v1/{listing}/", **{name: value})
    assert answer.status_code == 400
    assert answer.json()["field"] == name


@pytest.mark.parametrize("listing", LISTS)
def test_an_offset_past_the_end_is_an_empty_page(world, listing):
    for offset in (HUGE, "1" + "0" * 30, "5000"):
        answer = get(world, f"/api/v1/{listing}/", offset=offset)
        assert answer.status_code == 200 and answer.json()["results"] == []


@pytest.mark.parametrize("path", ["track/", "track/export"])
@pytest.mark.parametrize("name", ["start", "end"])
@pytest.mark.parametrize(
    "value",
    [
        "2024-13-45T00:00:00Z",
        "2024-02-30T10:00:00Z",
        "0001-01-01T00:00:00+01:00",
        "9999-12-31T23:59:59-01:00",
        "2024-05-10T25:00:00Z",
        "yesterday",
        "\x00",
    ],
)
def test_a_time_that_is_no_moment_is_a_400_naming_the_parameter(world, path, name, value):
    params = {name: value} | ({"format": "gpx"} if path.endswith("export") else {})
    answer = get(world, f"/api/v1/vehicles/{world.robot.id}/{path}", **params)
    assert answer.status_code == 400
    body = answer.json()
    assert body.get("field", body.get("where")) == name


def test_the_gpx_track_checks_its_times_too(world):
    answer = get(
        world,
        f"/api/v1/vehicles/{world.robot.id}/track/",
        start="2024-13-45T00:00:00Z",
        format="gpx",
    )
    assert answer.status_code == 400 and answer.json()["field"] == "start"


@pytest.mark.parametrize(
    "listing, name, value",
    [
        ("tasks", "vehicle", "abc"),
        ("tasks", "vehicle", HUGE),
        ("tasks", "vehicle", "-1"),
        ("tasks", "state", "flying"),
        ("tasks", "open", "maybe"),
        ("routes", "purpose", "everything"),
        ("events", "open", "2"),
        *((listing, "farm", "farm\x00a") for listing in LISTS if listing != "farms"),
        *((listing, "farm", "x" * 500) for listing in LISTS if listing != "farms"),
    ],
)
def test_a_filter_value_that_cannot_match_its_kind_is_a_400_naming_it(world, listing, name, value):
    answer = get(world, f"/api/v1/{listing}/", **{name: value})
    assert answer.status_code == 400
    assert answer.json()["field"] == name


def test_the_filters_still_filter(world):
    task = services.dispatch(
        vehicle=world.robot, kind="follow_waypoints", params={"route_id": world.route.id}
    )
    mine = get(world, "/api/v1/tasks/", vehicle=world.robot.id, state=task.state, open="true")
    assert mine.status_code == 200 and mine.json()["count"] == 1
    assert get(world, "/api/v1/tasks/", vehicle=world.tractor.id).json()["count"] == 0
    assert get(world, "/api/v1/routes/", purpose="work", farm="farm-a").json()["count"] == 1
    assert get(world, "/api/v1/routes/", farm="farm-b").json()["count"] == 0  # not theirs


@pytest.mark.parametrize(
    "method, path",
    [
        ("get", "/api/v1/vehicles/{id}/"),
        ("get", "/api/v1/vehicles/{id}/track/"),
        ("get", "/api/v1/vehicles/{id}/camera/"),
        ("get", "/api/v1/vehicles/{id}/track/export?format=gpx"),
        ("post", "/api/v1/vehicles/1/keys/{id}/revoke/"),
        ("get", "/api/v1/fields/{id}/"),
        ("delete", "/api/v1/places/{id}/"),
        ("get", "/api/v1/events/{id}/"),
        ("post", "/api/v1/events/{id}/acknowledge/"),
        ("get", "/api/v1/routes/{id}/export?format=gpx"),
        ("post", "/api/v1/tasks/{id}/cancel/"),
        ("post", "/api/v1/fields/{id}/coverage"),
        ("post", "/api/v1/fields/{id}/coverage/jobs"),
        ("get", "/cab/{id}/"),
        ("get", "/cab/{id}/state.json"),
        ("get", "/farms/farm-a/tasks/{id}/analysis/"),
        ("get", "/farms/farm-a/tasks/{id}/analysis/x.png"),
    ],
)
@pytest.mark.parametrize("bad_id", [HUGE, "1" + "0" * 40, "abc", "-3"])
def test_an_id_that_can_be_no_record_is_a_404(world, method, path, bad_id):
    client = world.client(world.owner)
    client.force_login(world.owner)  # the pages use the session
    answer = getattr(client, method)(path.replace("{id}", bad_id))
    assert answer.status_code == 404


def test_an_api_404_is_json(world):
    answer = get(world, f"/api/v1/vehicles/{HUGE}/")
    assert answer.status_code == 404 and "error" in answer.json()


@pytest.mark.parametrize("job", ["x" * 5000, "%00", "../../etc", "a b"])
def test_a_coverage_job_id_that_can_be_no_job_is_a_404(world, job):
    assert get(world, f"/api/v1/coverage/jobs/{job}").status_code == 404
