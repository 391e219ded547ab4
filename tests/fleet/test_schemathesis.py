"""The schema matches the API: schemathesis writes requests for every operation of
/api/schema/ (the farmer's API and the agent protocol), as the demo farm's owner with
the session cookie and CSRF token (and a vehicle's key for the agent routes), and every
answer must be no server error and match the schema. Bounded: a few examples an
operation and mode (valid and invalid data), no shrinking; a failure prints the request
that reproduces it."""

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest
import schemathesis
from django.contrib.auth import get_user_model
from django.core import signals
from django.core.management import call_command
from django.core.wsgi import get_wsgi_application
from django.db import close_old_connections
from django.test import Client
from django.utils import timezone
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.core.failures import FailureGroup
from schemathesis.specs.openapi.checks import response_schema_conformance

from fleet.models import Field, Place
from tasks import services
from tasks.models import Route
from vehicles import rules
from vehicles.models import EventKind, Vehicle, VehicleKey
from vehicles.said import Words

EXAMPLES = 8  # an operation and mode: about 750 requests in all
CHECKS = [not_a_server_error, response_schema_conformance]
# The doorbell waits up to 20 s for a command by design; its rules are tested in
# tests/vehicles/test_doorbell.py.
SLOW_BY_DESIGN = "/api/agent/v1/wait"
# The demo farm's records by the path they are found under, for the path parameters.
RECORDS: dict[str, list[int]] = {}


@dataclass
class Caller:
    app: object
    headers: dict[str, str]
    cookies: dict[str, str]
    answered: Counter = field(default_factory=Counter)  # (method path, status class)


@pytest.fixture
def demo_api(db, tmp_path, settings) -> Iterator[Caller]:
    """The demo farm with a task and an event, its owner logged in, a vehicle's key."""
    settings.MEDIA_ROOT = tmp_path
    call_command("seed_demo")
    owner = get_user_model().objects.get(username="farmer")
    # The fleet has just reported, so commands are carried out, not refused as offline.
    Vehicle.objects.filter(farm__slug="apelsvoll").update(online=True, last_seen=timezone.now())
    robot = Vehicle.objects.get(name="Alsvinn")
    route = Route.objects.create(
        farm=robot.farm, name="Probe", points=[[60.87, 10.61], [60.871, 10.611]], length_m=120
    )
    task = services.dispatch(vehicle=robot, kind="follow_waypoints", params={"route_id": route.id})
    event = rules.record(
        EventKind.BATTERY_LOW,
        Words("battery_low", {"vehicle": robot.name, "battery": 20}),
        farm_id=robot.farm_id,
        vehicle=robot,
    )
    key, secret = VehicleKey.issue(robot)
    RECORDS.update(
        vehicles=list(Vehicle.objects.values_list("id", flat=True)),
        fields=list(Field.objects.values_list("id", flat=True)),
        places=list(Place.objects.values_list("id", flat=True)),
        routes=[route.id],
        tasks=[task.id],
        events=[event.id],
        keys=[key.id],
    )
    browser = Client()
    browser.force_login(owner)
    browser.get("/login/")  # sets the CSRF cookie
    session, csrf = browser.cookies["sessionid"].value, browser.cookies["csrftoken"].value
    # Requests go through the real WSGI handler on the test's own connection. As Django's
    # test client does (which connects it again after each request, so this comes after
    # the login), its end-of-request connection closing is off meanwhile: with
    # PostgreSQL it would close the test's transaction under it.
    signals.request_started.disconnect(close_old_connections)
    signals.request_finished.disconnect(close_old_connections)
    yield Caller(
        app=get_wsgi_application(),
        headers={"X-CSRFToken": csrf, "Authorization": f"Bearer {secret}"},
        cookies={"sessionid": session, "csrftoken": csrf},
    )
    signals.request_started.connect(close_old_connections)
    signals.request_finished.connect(close_old_connections)


def flatmap_path_parameters(context, path_parameters):
    """Ids of the demo farm's records as well as made-up ones, so the operations are
    tried on a real vehicle, field, route, task or event too."""
    if not path_parameters:
        return st.just(path_parameters)
    path = context.operation.path
    choices = {}
    for name, value in path_parameters.items():
        kind = "keys" if name == "key_id" else next((k for k in RECORDS if f"/{k}/" in path), "")
        real = RECORDS.get(kind, [])
        choices[name] = (
            st.sampled_from([value, *real]) if isinstance(value, int) else st.just(value)
        )
    if "slug" in choices:
        choices["slug"] = st.sampled_from([path_parameters["slug"], "apelsvoll"])
    return st.fixed_dictionaries(choices)


def flatmap_body(context, body):
    """A new record's farm is often the demo farm, and a command's vehicle a real one."""
    if not isinstance(body, dict):
        return st.just(body)
    mine = dict(body)
    if "farm" in body:
        mine["farm"] = "apelsvoll"
    if "vehicle" in body and RECORDS.get("vehicles"):
        mine["vehicle"] = RECORDS["vehicles"][0]
    return st.sampled_from([body, mine])


def operations(app):
    schema = schemathesis.openapi.from_wsgi("/api/schema/?format=json", app)
    schema.hook(flatmap_path_parameters)
    schema.hook(flatmap_body)
    found = [result.ok() for result in schema.get_all_operations()]
    # Deletions last, so the other operations still find the demo farm's records.
    found.sort(key=lambda operation: operation.method.upper() == "DELETE")
    return [operation for operation in found if operation.path != SLOW_BY_DESIGN]


def failures_of(operation, mode: GenerationMode, caller: Caller) -> list[str]:
    found: list[str] = []

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        phases=[Phase.explicit, Phase.generate],  # no shrinking: the first failure is shown
        suppress_health_check=list(HealthCheck),
        derandomize=True,
        database=None,
    )
    def run(case) -> None:
        name = f"{operation.method.upper()} {operation.path}"
        response = case.call(headers=caller.headers, cookies=caller.cookies)
        caller.answered[name, response.status_code // 100] += 1
        try:
            case.validate_response(response, checks=CHECKS, headers=caller.headers)
        except FailureGroup as failure:
            found.append(f"{name} ({mode.value}): {failure}")

    run()
    return found


def test_every_operation_answers_without_a_server_error_and_as_the_schema_says(demo_api):
    listed, failures = operations(demo_api.app), []
    for operation in listed:
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):
            failures += failures_of(operation, mode, demo_api)
    assert not failures, f"{len(failures)} failures:\n" + "\n".join(failures[:20])
    # The run reached the API as the owner: most operations answered 2xx at least once.
    succeeded = {name for (name, kind), _ in demo_api.answered.items() if kind == 2}
    never = sorted({name for name, _ in demo_api.answered} - succeeded)
    print(
        f"\n{len(listed)} operations, {sum(demo_api.answered.values())} requests, "
        f"{len(succeeded)} answered 2xx at least once; never: {never}"
    )
    assert len(listed) > 40 and len(succeeded) > 30, never
