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


def test_acknowledge_all_marks_every_open_event_of_the_farm_and_no_other(world):
    mine = [
        Event.objects.create(farm=world.farm_a, vehicle=world.robot, kind="offline", message=m)
        for m in ("one", "two", "three")
    ]
    earlier = Event.objects.create(farm=world.farm_a, kind="stop", message="seen")
    earlier.acknowledge(world.owner)
    theirs = Event.objects.create(farm=world.farm_b, kind="offline", message="B's robot")
    url = f"/api/v1/farms/{world.farm_a.slug}/events/acknowledge-all"
    response = world.client(world.operator).post(url)
    assert response.status_code == 200
    assert sorted(response.json()["acknowledged_ids"]) == sorted(e.id for e in mine)
    assert not Event.objects.filter(farm=world.farm_a).unacknowledged().exists()
    earlier.refresh_from_db()
    assert earlier.acknowledged_by == world.owner  # kept who saw it first
    theirs.refresh_from_db()
    assert theirs.acknowledged_at is None


def test_acknowledge_all_is_for_operators_and_owners_of_that_farm_only(world):
    Event.objects.create(farm=world.farm_a, kind="offline", message="open")
    url = f"/api/v1/farms/{world.farm_a.slug}/events/acknowledge-all"
    assert world.client(world.viewer).post(url).status_code == 403
    assert world.client(world.outsider).post(url).status_code == 404
    assert Event.objects.filter(farm=world.farm_a).unacknowledged().count() == 1
