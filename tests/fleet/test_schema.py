"""The OpenAPI schema validates with warnings as failures; the docs page is served."""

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
