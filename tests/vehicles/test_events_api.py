"""/api/v1/events/: the farm's events, acknowledged by operators and owners."""

from vehicles.models import Event


def test_members_list_and_acknowledge_their_farms_events(world):
    event = Event.objects.create(
        farm=world.farm_a,
        vehicle=world.robot,
        kind="battery_low",
        message="Alsvinn battery at 20 %",
    )
    Event.objects.create(farm=world.farm_b, kind="offline", message="B's robot")
    listing = world.client(world.viewer).get("/api/v1/events/").json()["results"]
    assert [e["message"] for e in listing] == ["Alsvinn battery at 20 %"]
    url = f"/api/v1/events/{event.id}/acknowledge/"
    assert world.client(world.viewer).post(url).status_code == 403
    assert world.client(world.outsider).post(url).status_code == 404
    response = world.client(world.operator).post(url)
    assert response.status_code == 200 and response.json()["acknowledged"]
    still_open = world.client(world.viewer).get("/api/v1/events/", {"open": 1}).json()
    assert still_open["results"] == []
