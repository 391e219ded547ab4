"""Personas shared by the whole suite: farm A with its owner, operator and viewer,
an outsider who owns farm B, and vehicles with their keys on both farms."""

from dataclasses import dataclass
from datetime import UTC, datetime

import pytest
from django.contrib.auth import get_user_model
from django.utils import timezone
from rest_framework.test import APIClient

from fleet.models import Farm, Field, Membership, Role
from tasks.models import Route
from vehicles.models import Vehicle, VehicleKey

FARM_A_LAT, FARM_A_LON = 60.8707, 10.6108


def square(lat: float, lon: float, half_deg: float = 0.001) -> dict:
    ring = [
        [lon - half_deg, lat - half_deg],
        [lon + half_deg, lat - half_deg],
        [lon + half_deg, lat + half_deg],
        [lon - half_deg, lat + half_deg],
    ]
    return {"type": "Polygon", "coordinates": [ring + [ring[0]]]}


def now_iso() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def report_sample(seq: int, speed: float = 1.2, **overrides) -> dict:
    """One sample of an agent's report, at the demo yard, now."""
    base = {
        "seq": seq,
        "t": now_iso(),
        "lat": 60.8707,
        "lon": 10.6108,
        "heading": 90.0,
        "speed": speed,
        "battery": 80.0,
        "state": "idle",
    }
    return base | overrides


def _in_a_test_transaction(request) -> bool:
    """The test runs inside a transaction of its own (django_db, not transaction=True)."""
    names = request.fixturenames
    marker = request.node.get_closest_marker("django_db")
    if "transactional_db" in names or "live_server" in names:
        return False
    if marker is not None and marker.kwargs.get("transaction"):
        return False
    return "db" in names or marker is not None


@pytest.fixture(autouse=True)
def writer_in_the_tests_transaction(request):
    """Reports are written by the server's writer thread in every test, as in every
    server. What a test inside its own transaction has written is seen only through
    its connection, so for such a test the writer borrows it (as Django's live server
    thread does); a test with transaction=True has the writer use its own."""
    if not _in_a_test_transaction(request):
        yield
        return
    from django.db import DEFAULT_DB_ALIAS, connections

    from vehicles.agent.views import WRITER

    tests_connection = connections[DEFAULT_DB_ALIAS]  # the object, not the thread's proxy
    tests_connection.inc_thread_sharing()
    WRITER.borrowed = tests_connection
    try:
        yield
    finally:
        WRITER.borrowed = None
        tests_connection.dec_thread_sharing()


@dataclass
class World:
    farm_a: Farm
    farm_b: Farm
    owner: object
    operator: object
    viewer: object
    outsider: object
    robot: Vehicle
    tractor: Vehicle
    charger: Vehicle
    robot_b: Vehicle
    robot_key: str
    tractor_key: str
    charger_key: str
    robot_b_key: str
    field: Field
    route: Route
    route_b: Route

    def client(self, user=None) -> APIClient:
        client = APIClient()
        if user is not None:
            client.force_authenticate(user)
        return client

    def agent(self, key: str) -> APIClient:
        client = APIClient()
        client.credentials(HTTP_AUTHORIZATION=f"Bearer {key}")
        return client


def _user(name: str):
    return get_user_model().objects.create_user(username=name, password=f"{name}-pass-123")


@pytest.fixture
def world(db) -> World:
    farm_a = Farm.objects.create(
        name="Farm A",
        slug="farm-a",
        lat=FARM_A_LAT,
        lon=FARM_A_LON,
        boundary=square(FARM_A_LAT, FARM_A_LON, 0.01),
    )
    farm_b = Farm.objects.create(name="Farm B", slug="farm-b", lat=59.66, lon=10.78)
    owner, operator, viewer, outsider = (
        _user(n) for n in ("owner", "operator", "viewer", "outsider")
    )
    for user, role in ((owner, Role.OWNER), (operator, Role.OPERATOR), (viewer, Role.VIEWER)):
        Membership.objects.create(user=user, farm=farm_a, role=role)
    Membership.objects.create(user=outsider, farm=farm_b, role=Role.OWNER)
    # Farm A's vehicles have just reported: a command to them is not refused as offline.
    heard = {"online": True, "last_seen": timezone.now()}
    robot = Vehicle.objects.create(
        farm=farm_a, name="Alsvinn", kind="robot_tractor", lat=FARM_A_LAT, lon=FARM_A_LON, **heard
    )
    tractor = Vehicle.objects.create(farm=farm_a, name="Arvaker", kind="manned_tractor", **heard)
    charger = Vehicle.objects.create(
        farm=farm_a,
        name="ACS",
        kind="charging_station",
        lat=FARM_A_LAT + 0.0005,
        lon=FARM_A_LON,
        **heard,
    )
    robot_b = Vehicle.objects.create(farm=farm_b, name="Robbie", kind="robot_tractor")
    field = Field(
        farm=farm_a,
        name="Storåker",
        boundary=square(FARM_A_LAT + 0.003, FARM_A_LON),
        entry_lat=FARM_A_LAT + 0.002,
        entry_lon=FARM_A_LON,
        exit_lat=FARM_A_LAT + 0.002,
        exit_lon=FARM_A_LON + 0.0005,
    )
    field.clean()
    field.save()
    points = [[FARM_A_LAT, FARM_A_LON], [FARM_A_LAT + 0.001, FARM_A_LON + 0.001]]
    route = Route.objects.create(farm=farm_a, name="Row 1", points=points, length_m=125.0)
    route_b = Route.objects.create(farm=farm_b, name="B row", points=points, length_m=125.0)
    keys = [VehicleKey.issue(v)[1] for v in (robot, tractor, charger, robot_b)]
    return World(
        farm_a,
        farm_b,
        owner,
        operator,
        viewer,
        outsider,
        robot,
        tractor,
        charger,
        robot_b,
        *keys,
        field,
        route,
        route_b,
    )


@pytest.fixture(autouse=True)
def a_channel_layer_per_test():
    """Each test gets channel layers of its own, as each server process has. A test runs
    on an event loop of its own, and channels_redis keeps per-channel locks that a task
    on the loop releases: when a loop closes with such a task pending (a busy machine,
    a test that failed), the lock stays held in the shared layer and every later test
    that receives fails with "bound to a different event loop"."""
    from channels.layers import channel_layers

    channel_layers.backends.clear()
    yield
    channel_layers.backends.clear()


@pytest.fixture(autouse=True)
def no_server_errors():
    """No request in the suite may end in a 500: Django signals every unhandled exception."""
    from django.core.signals import got_request_exception

    failures = []

    def record(sender, request=None, **kwargs):
        failures.append(getattr(request, "path", "?"))

    got_request_exception.connect(record)
    yield
    got_request_exception.disconnect(record)
    assert not failures, f"server error (500) on {failures}"
