def test_a_member_gets_the_upload_page_with_leaflet_and_its_script(world, client):
    client.force_login(world.operator)

    page = client.get("/farms/farm-a/upload/")

    assert page.status_code == 200
    assert b"leaflet/leaflet.js" in page.content
    assert b"js/upload.js" in page.content
    assert page.context["config"]["can_upload"] is True


def test_a_viewer_sees_the_page_but_is_told_they_cannot_upload(world, client):
    client.force_login(world.viewer)

    page = client.get("/farms/farm-a/upload/")

    assert page.context["config"]["can_upload"] is False
    assert b"not upload them" in page.content


def test_another_farms_upload_page_is_a_404(world, client):
    client.force_login(world.outsider)

    assert client.get("/farms/farm-a/upload/").status_code == 404


def test_the_page_needs_a_login(world, client):
    assert client.get("/farms/farm-a/upload/").status_code == 302
