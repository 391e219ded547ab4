"""The server-rendered pages: login required, farm-scoped, and what they hand the scripts."""

import json
import re

import pytest
from django.contrib.auth import get_user_model
from django.test import Client

pytestmark = pytest.mark.django_db


def browser(user=None) -> Client:
    client = Client()
    if user is not None:
        client.force_login(user)
    return client


def page_config(response) -> dict:
    found = re.search(
        r'<script id="fleet-config" type="application/json">(.*?)</script>',
        response.content.decode(),
        re.S,
    )
    return json.loads(found.group(1))


@pytest.mark.parametrize("path", ["/", "/farms/farm-a/", "/farms/farm-a/fleet/"])
def test_every_page_needs_a_login(world, path):
    response = browser().get(path)
    assert response.status_code == 302
    assert response["Location"].startswith("/login/?next=")


@pytest.mark.parametrize("path", ["/farms/farm-a/", "/farms/farm-a/fleet/"])
def test_another_farms_pages_are_not_found(world, path):
    assert browser(world.outsider).get(path).status_code == 404


def test_home_takes_a_member_to_their_farm_map(world):
    response = browser(world.viewer).get("/")
    assert response.status_code == 302 and response["Location"] == "/farms/farm-a/"


def test_home_tells_a_user_with_no_farm_to_ask_the_owner(world):
    loner = get_user_model().objects.create_user("loner", password="loner-pass-123")
    assert b"Ask the farm's owner" in browser(loner).get("/").content


def test_the_dashboard_hands_its_scripts_the_farm_the_role_and_the_tile_layers(world, settings):
    settings.LEAFLET_CONFIG = {
        **settings.LEAFLET_CONFIG,
        "TILES": [("Farm aerial", "https://tiles.example/{z}/{x}/{y}.jpg", {"maxZoom": 20})],
    }
    response = browser(world.owner).get("/farms/farm-a/")
    config = page_config(response)
    assert config["farm"]["slug"] == "farm-a"
    assert config["role"] == "owner" and config["can_command"] and config["can_manage"]
    assert config["tiles"] == [
        {
            "name": "Farm aerial",
            "url": "https://tiles.example/{z}/{x}/{y}.jpg",
            "options": {"maxZoom": 20},
        }
    ]
    assert config["live_path"] == "/ws/farms/farm-a/live/"
    assert config["offline_after"] == settings.OFFLINE_AFTER
    assert set(config["motion_commands"]) == {
        "go_to_field",
        "follow_leader",
        "follow_waypoints",
        "go_to_charging_station",
    }


def test_leaflet_comes_from_our_own_static_files_never_a_cdn(world):
    html = browser(world.owner).get("/farms/farm-a/").content.decode()
    assert "/static/leaflet/leaflet.js" in html
    assert "/static/leaflet/draw/leaflet.draw.js" in html
    assert not re.search(r'<(script|link)[^>]+(src|href)="https?://', html)


def test_a_viewer_gets_no_command_buttons(world):
    response = browser(world.viewer).get("/farms/farm-a/")
    html = response.content.decode()
    config = page_config(response)
    assert not config["can_command"] and not config["can_manage"]
    assert re.search(r'<button id="stop-all"[^>]*disabled', html)
    assert 'id="draw-field"' not in html


def test_an_operator_commands_but_does_not_manage_the_fleet(world):
    response = browser(world.operator).get("/farms/farm-a/fleet/")
    config = page_config(response)
    assert config["can_command"] and not config["can_manage"]
    assert b'id="add-vehicle"' not in response.content


def test_the_fleet_page_lets_an_owner_add_vehicles(world):
    response = browser(world.owner).get("/farms/farm-a/fleet/")
    assert response.status_code == 200
    assert b'id="add-vehicle"' in response.content


def test_the_pages_scripts_are_served_without_a_proxy_outside_production(world):
    response = browser().get("/static/js/dashboard.js")
    assert response.status_code == 200
    assert b"".join(response.streaming_content).startswith(b"//")
