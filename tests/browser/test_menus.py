"""Clicking a vehicle opens its contextual menu: exactly the paper's Table 1."""

import io

import pytest
from PIL import Image
from playwright.sync_api import expect

pytestmark = pytest.mark.browser

ROBOT_MENU = ["Go to field", "Follow leader", "Follow waypoints", "Go to charging station", "Stop"]
STATION_MENU = ["Plug cable", "Unplug cable", "Stop"]


def open_menu(page, name: str):
    page.locator(f'.vehicle[data-name="{name}"]').click()
    sheet = page.locator("#vehicle-sheet")
    expect(sheet.locator("h2")).to_have_text(name)
    return sheet


def menu_items(sheet) -> list[str]:
    return [text.strip() for text in sheet.locator(".menu button").all_inner_texts()]


def test_the_robot_tractor_menu_is_exactly_table_1(open_page, live):
    live.reset()
    sheet = open_menu(open_page(), "Alsvinn")
    expect(sheet.locator(".menu button")).to_have_count(5)
    assert menu_items(sheet) == ROBOT_MENU


def test_the_charging_station_menu_is_exactly_table_1(open_page, live):
    live.reset()
    sheet = open_menu(open_page(), "ACS")
    expect(sheet.locator(".menu button")).to_have_count(3)
    assert menu_items(sheet) == STATION_MENU


def test_the_manned_tractor_shows_battery_and_the_camera_refreshed_live(open_page, live):
    live.reset()
    page = open_page()
    sheet = open_menu(page, "Arvaker")
    expect(sheet.locator(".menu button")).to_have_count(0)
    expect(sheet.locator(".battery-big")).to_contain_text("64 %")
    frame = io.BytesIO()
    Image.new("RGB", (64, 48), (40, 120, 40)).save(frame, "JPEG")
    answer = live.agents["Arvaker"].client.post(
        "/api/agent/v1/camera", content=frame.getvalue(), headers={"Content-Type": "image/jpeg"}
    )
    assert answer.status_code == 204
    image = sheet.locator("img.camera")
    expect(image).to_be_visible(timeout=2000)
    assert image.evaluate("img => img.naturalWidth") == 64
