"""The OpenAPI schema validates with warnings as failures; the docs page is served."""

import json

from django.core.management import call_command


def test_the_schema_validates_without_warnings(tmp_path):
    call_command("spectacular", "--validate", "--fail-on-warn", "--file", str(tmp_path / "s.yml"))
    text = (tmp_path / "s.yml").read_text()
    assert "/api/v1/tasks/" in text
    assert "/api/v1/vehicles/{id}/track/" in text


def test_swagger_ui_is_served_offline(client, db):
    page = client.get("/api/docs/")
    assert page.status_code == 200
    assert b"drf_spectacular_sidecar" in page.content  # no CDN


def schema(tmp_path) -> dict:
    call_command("spectacular", "--format", "openapi-json", "--file", str(tmp_path / "s.json"))
    return json.loads((tmp_path / "s.json").read_text())


def test_an_events_vehicle_name_may_be_null_as_it_is_for_a_farm_wide_event(tmp_path):
    event = schema(tmp_path)["components"]["schemas"]["Event"]["properties"]
    assert event["vehicle_name"].get("nullable") is True


def test_a_vehicles_key_list_has_the_shape_the_schema_gives(world, tmp_path):
    answer = world.client(world.owner).get(f"/api/v1/vehicles/{world.robot.id}/keys/")
    ok = schema(tmp_path)["paths"]["/api/v1/vehicles/{id}/keys/"]["get"]["responses"]["200"]
    shape = ok["content"]["application/json"]["schema"]
    assert answer.status_code == 200
    if shape.get("type") == "array":
        assert isinstance(answer.json(), list)
    else:
        assert set(answer.json()) >= {"count", "results"}


def test_the_agent_api_is_in_the_schema_with_its_bearer_key(tmp_path):
    document = schema(tmp_path)
    for path in ("/api/agent/v1/report", "/api/agent/v1/wait", "/api/agent/v1/camera"):
        operation = document["paths"][path]["post"]
        assert {"agentKey": []} in operation["security"], path
        assert {"200", "204"} & set(operation["responses"]), path
        assert "400" in operation["responses"] or path.endswith("camera"), path
    report = document["paths"]["/api/agent/v1/report"]["post"]
    body = report["requestBody"]["content"]["application/json"]["schema"]
    assert body["$ref"].endswith("/AgentReport")
    assert document["components"]["securitySchemes"]["agentKey"]["scheme"] == "bearer"
