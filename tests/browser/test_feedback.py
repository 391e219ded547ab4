"""Menus offer what is possible now, and what they say agrees with what happened:
Plug and Unplug only when they can be done, one red message for a command the vehicle
refuses, an offline vehicle said before a pick and a command that waits saying until
when, a waiting robot saying why, a following task saying how it goes."""

import re

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import YARD, live_and_fresh, now_iso
from tests.browser.test_menus import open_menu

pytestmark = pytest.mark.browser

STATION = (YARD[0], YARD[1] + 0.00018)


def report(live, name: str, lat: float, lon: float, task_status=None, **sample) -> dict:
    """One report with extras (the conftest's Agent.report sends none)."""
    agent = live.agents[name]
    agent.seq += 1
    body = {
        "seq": agent.seq,
        "t": now_iso(),
        "lat": lat,
        "lon": lon,
        "heading": sample.pop("heading", 90.0),
        "speed": sample.pop("speed", 0.0),
        "battery": sample.pop("battery", 80.0),
        **sample,
    }
    answer = agent.client.post(
        "/api/agent/v1/report",
        json={"boot_id": agent.boot_id, "samples": [body], "task_status": task_status or []},
    )
    answer.raise_for_status()
    return answer.json()


def test_unplug_only_when_plugged_and_plug_only_with_a_robot_docked(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    sheet = open_menu(page, "ACS")
    plug = sheet.get_by_role("button", name="Plug cable", exact=True)
    unplug = sheet.get_by_role("button", name="Unplug cable")
    expect(plug).to_be_disabled()
    expect(unplug).to_be_disabled()
    expect(sheet.locator(".why-not")).to_contain_text("no robot is standing at the station")
    expect(sheet.locator(".why-not")).to_contain_text("nothing is plugged in")
    live.agents["Alsvinn"].report(*STATION, state="charging")
    expect(plug).to_be_enabled()
    expect(unplug).to_be_disabled()
    live.agents["ACS"].report(*STATION, heading=0, state="plugged")
    expect(unplug).to_be_enabled()
    expect(plug).to_be_disabled()


def test_a_command_the_vehicle_refuses_shows_one_red_message(open_page, live):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    live.agents["ACS"].report(*STATION, heading=0, state="plugged")
    sheet = open_menu(page, "ACS")
    sheet.get_by_role("button", name="Unplug cable").click()
    expect(sheet.get_by_role("status")).to_contain_text("Sent: Unplug cable")
    directive = live.agents["ACS"].report(*STATION, heading=0, state="plugged")["directive"]
    refusal = "cannot unplug: the cable is moving to robot"
    live.agents["ACS"].report(
        *STATION,
        heading=0,
        state="moving_to_robot",
        task_status=[
            {
                "task_id": directive["task_id"],
                "revision": directive["revision"],
                "status": "failed",
                "progress": 0.0,
                "message": refusal,
            }
        ],
    )
    result = sheet.locator(".result")
    expect(result.get_by_role("alert")).to_contain_text(f"ACS refused Unplug cable: {refusal}")
    expect(result.locator(".ok")).to_have_count(0)
    expect(page.locator("#toast")).to_be_hidden()  # the menu said it: no second red message


def test_an_offline_robot_says_so_before_a_pick_and_the_command_waits_saying_until_when(
    open_page, live
):
    live.reset()
    page = open_page()
    live_and_fresh(page, live)
    sheet = open_menu(page, "Alsvinn")
    note = sheet.locator(".offline-note")
    expect(note).to_have_count(0)
    # Alsvinn falls silent: the menu says it is offline before anything is picked.
    expect(note).to_contain_text("Alsvinn is offline", timeout=15_000)
    sheet.get_by_role("button", name="Follow waypoints").click()
    routes = live.api().get("/api/v1/routes/", params={"farm": "apelsvoll"}).json()["results"]
    sheet.get_by_label("Route").select_option(
        str(next(r["id"] for r in routes if r["name"] == "Row 1"))
    )
    sheet.get_by_role("button", name="Follow waypoints…").click()
    expect(sheet.locator(".confirm")).to_contain_text("Alsvinn is offline")
    sheet.get_by_role("button", name="Send and wait").click()
    status = sheet.get_by_role("status")
    expect(status).to_have_text(
        re.compile(r"Waiting for Alsvinn to come back, gives up at \d\d:\d\d\.")
    )
    expect(sheet.locator(".result .ok")).to_have_count(0)
    page.get_by_role("button", name="Tasks").click()
    card = page.locator("#tasks-panel .task[data-state=queued]")
    expect(card).to_contain_text("Waiting for Alsvinn to come back, gives up at")
    # It comes back within the wait: it is given the command.
    directive = live.agents["Alsvinn"].report(YARD[0], YARD[1] + 0.001)["directive"]
    assert directive["kind"] == "follow_waypoints"


def test_a_following_robot_says_how_it_goes_and_why_it_waits(open_page, live):
    live.reset()
    farmer = live.api()
    robot, tractor = live.vehicle("Alsvinn"), live.vehicle("Arvaker")
    created = farmer.post(
        "/api/v1/tasks/",
        json={
            "vehicle": robot["id"],
            "kind": "follow_leader",
            "params": {"leader_id": tractor["id"], "mode": "right", "lambda_m": 7.0},
        },
    ).json()
    page = open_page()
    live_and_fresh(page, live)
    status = {"task_id": created["id"], "revision": created["revision"], "progress": 0.0}
    lat, lon = YARD[0], YARD[1] + 0.001
    report(
        live,
        "Alsvinn",
        lat,
        lon,
        state="following_leader",
        speed=1.8,
        task_status=[{**status, "status": "running", "message": "joining (25 m to go)"}],
    )
    page.get_by_role("button", name="Tasks").click()
    card = page.locator(f'#tasks-panel .task[data-task="{created["id"]}"]')
    expect(card.locator(".percent")).to_have_text("joining (25 m to go)")
    expect(card).not_to_contain_text("0 %")
    waiting = "waiting: leader stopped"
    report(
        live,
        "Alsvinn",
        lat,
        lon,
        state="following_leader",
        extras={"waiting": waiting, "waiting_for_leader": False},
        task_status=[{**status, "status": "running", "message": waiting}],
    )
    expect(card.locator(".percent")).to_have_text(waiting)
    group = page.locator(f'#tasks-panel .vehicle-tasks[data-vehicle="{robot["id"]}"]')
    expect(group.locator(".waiting")).to_have_text("Waiting: leader stopped")
    page.locator("#side-panel [data-close]").click()
    sheet = open_menu(page, "Alsvinn")
    expect(sheet.locator(".waiting-note")).to_have_text("Waiting: leader stopped")


def test_the_follow_leader_form_says_which_side_and_after_the_turns(open_page, live):
    live.reset()
    sheet = open_menu(open_page(), "Alsvinn")
    sheet.get_by_role("button", name="Follow leader").click()
    sheet.get_by_label("Leader").select_option(label="Arvaker")
    note = sheet.locator(".side-note")
    expect(note).to_have_text("Alsvinn drives in Arvaker's tracks, 7 m behind it.")
    sheet.locator("label", has_text="Right").click()
    expect(note).to_contain_text("starts on Arvaker's right, 7 m out")
    expect(note).to_contain_text("After each headland turn it keeps to the unworked side")
    expect(note).to_contain_text("it is on Arvaker's left")
    assert live.api().get("/api/v1/tasks/", params={"open": 1}).json()["results"] == []
