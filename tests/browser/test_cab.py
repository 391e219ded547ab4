"""The cab page on the tractor's tablet shows the advice a struggling follower needs."""

import pytest
from playwright.sync_api import expect

from tests.browser.conftest import PHONE, YARD, now_iso

pytestmark = pytest.mark.browser

TABLET = {"width": 800, "height": 1280}


def follower_reports(live, **extras) -> None:
    """Alsvinn reports once while following, with the extras the robot agent sends."""
    agent = live.agents["Alsvinn"]
    agent.seq += 1
    lat, lon = YARD
    sample = {
        "seq": agent.seq,
        "t": now_iso(),
        "lat": lat + 0.0002,
        "lon": lon + 0.0011,
        "heading": 90.0,
        "speed": 1.8,
        "battery": 80.0,
        "state": "following_leader",
        "extras": extras,
    }
    answer = agent.client.post(
        "/api/agent/v1/report",
        json={"boot_id": agent.boot_id, "samples": [sample], "task_status": []},
    )
    answer.raise_for_status()


@pytest.mark.parametrize("viewport", [TABLET, PHONE], ids=["tablet", "phone"])
def test_the_driver_is_told_to_slow_down_when_the_follower_is_saturated(live, open_page, viewport):
    live.reset()
    tractor, robot = live.vehicle("Arvaker"), live.vehicle("Alsvinn")
    created = live.api().post(
        "/api/v1/tasks/",
        json={
            "vehicle": robot["id"],
            "kind": "follow_leader",
            "params": {"leader_id": tractor["id"], "mode": "right", "lambda_m": 7.0},
        },
    )
    assert created.status_code == 201, created.text
    try:
        lat, lon = YARD
        # 9 km/h on the road: more than the robot (2.5 m/s, less a 10 % margin) can hold.
        live.agents["Arvaker"].report(lat + 0.0003, lon + 0.0011, speed=2.5, state="driving")
        follower_reports(live, slot_error_m=1.6, saturated=True, slot_speed_mps=2.5)
        page = open_page("farmer", viewport, f"/cab/{tractor['id']}/")
        advice = page.locator("#cab-advice")
        expect(advice).to_contain_text("Slow down to")
        expect(advice).to_contain_text("7.5 km/h")  # (0.9 · 2.5 − 0.16) m/s
        expect(page.locator("[data-follower='Alsvinn']")).to_contain_text("1.6 m from its slot")
        expect(page.locator("[data-follower='Alsvinn']")).to_contain_text("At its limit")
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= viewport["width"], "the cab page must not scroll sideways"
    finally:
        live.reset()


HOLD = """async () => {
  const { holdAdvice } = await import("/static/js/cab.js");
  const slow = (kmh) => ({ message: `slow down to ${kmh} km/h`, target_speed_kmh: kmh,
                           followers: ["Alsvinn"] });
  const shown = (held) => held.advice && held.advice.target_speed_kmh;
  const held = holdAdvice({ advice: null, until: 0 }, slow(5), 0, 3000);
  return {
    cleared_after_1s: shown(holdAdvice(held, null, 1000, 3000)),
    cleared_after_3s: shown(holdAdvice(held, null, 3000, 3000)),
    lower_at_once: shown(holdAdvice(held, slow(4), 500, 3000)),
    higher_after_1s: shown(holdAdvice(held, slow(5.5), 1000, 3000)),
    higher_after_3s: shown(holdAdvice(held, slow(5.5), 3000, 3000)),
  };
}"""


def test_an_advice_is_held_three_seconds_but_a_lower_speed_shows_at_once(live, open_page):
    tractor = live.vehicle("Arvaker")
    page = open_page("farmer", TABLET, f"/cab/{tractor['id']}/")
    assert page.evaluate(HOLD) == {
        "cleared_after_1s": 5,
        "cleared_after_3s": None,
        "lower_at_once": 4,
        "higher_after_1s": 5,
        "higher_after_3s": 5.5,
    }
