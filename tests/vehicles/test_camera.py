"""POST /api/agent/v1/camera keeps the latest frame; the farmer reads it."""

from vehicles.models import CameraFrame

JPEG = b"\xff\xd8\xff\xe0" + b"\x00" * 100 + b"\xff\xd9"


def test_it_keeps_only_the_latest_frame(world):
    agent = world.agent(world.tractor_key)
    assert agent.post("/api/agent/v1/camera", JPEG, content_type="image/jpeg").status_code == 204
    newer = JPEG + b"2"
    agent.post("/api/agent/v1/camera", newer, content_type="image/jpeg")
    assert CameraFrame.objects.count() == 1
    response = world.client(world.viewer).get(f"/api/v1/vehicles/{world.tractor.id}/camera/")
    assert response.status_code == 200 and response.content == newer


def test_it_refuses_what_is_not_a_jpeg(world):
    agent = world.agent(world.tractor_key)
    response = agent.post("/api/agent/v1/camera", b"GIF89a...", content_type="image/jpeg")
    assert response.status_code == 400
    assert CameraFrame.objects.count() == 0


def test_another_farm_cannot_see_the_frame(world):
    world.agent(world.tractor_key).post("/api/agent/v1/camera", JPEG, content_type="image/jpeg")
    response = world.client(world.outsider).get(f"/api/v1/vehicles/{world.tractor.id}/camera/")
    assert response.status_code == 404


def test_it_needs_a_key(world):
    response = world.client().post("/api/agent/v1/camera", JPEG, content_type="image/jpeg")
    assert response.status_code == 401
