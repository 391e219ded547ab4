"""/api/v1/routes/: list, detail and delete, scoped to the farm."""

from tasks.models import Route


def test_routes_are_scoped_and_deleted_by_operators(world):
    names = [r["name"] for r in world.client(world.viewer).get("/api/v1/routes/").json()["results"]]
    assert names == ["Row 1"]
    url = f"/api/v1/routes/{world.route.id}/"
    assert world.client(world.outsider).get(url).status_code == 404
    assert world.client(world.viewer).delete(url).status_code == 403
    assert world.client(world.operator).delete(url).status_code == 204
    assert not Route.objects.filter(pk=world.route.id).exists()
