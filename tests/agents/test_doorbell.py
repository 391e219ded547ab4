"""The agent's doorbell: a command rings the link, which reports at once to hear it."""

import time

import pytest

import agents.doorbell
from agents.clock import VirtualClock
from agents.link import Link, SampleBuffer
from tests.agents.test_link import sample
from tests.waiting import wait_until

# Without a ring, a link with nothing new to send reports once per idle interval:
# so long here that only the doorbell can bring a command within the test's wait.
IDLE_S = 60.0


@pytest.fixture
def idle_link(fake_server, tmp_path):
    """Links to the fake server that report only once per IDLE_S unless rung;
    each is closed at the end of the test."""
    opened: list[Link] = []

    def open_link(doorbell: bool = True) -> Link:
        buffer = SampleBuffer(str(tmp_path / f"buffer-{len(opened)}.sqlite3"))
        opened.append(
            Link(
                fake_server.url,
                fake_server.key,
                VirtualClock(),
                buffer=buffer,
                idle_interval_s=IDLE_S,
                doorbell=doorbell,
            ).start()
        )
        return opened[-1]

    yield open_link
    for link in opened:
        link.close()


def first_report(server, link: Link) -> None:
    """The first report answered, the doorbell waiting, and the link quiet again
    (the first answer rings once: a command may have come before it listened)."""
    link.submit(sample(0))
    wait_until(lambda: link.latest_answer is not None)
    wait_until(lambda: server.waits >= 2 and link.doorbell.rings == 1)
    quiet(server)


def quiet(server, for_s: float = 0.3) -> None:
    seen = -1
    while seen != len(server.reports):
        seen = len(server.reports)
        time.sleep(for_s)


def test_a_stop_rings_the_doorbell_and_the_next_report_brings_it(fake_server, idle_link):
    fake_server.doorbell, fake_server.wait_s = True, 30.0
    link = idle_link()
    first_report(fake_server, link)
    reports = len(fake_server.reports)
    fake_server.command(stop=True)
    wait_until(lambda: link.latest_answer["stop"] is True, timeout_s=5.0)
    wait_until(lambda: link.doorbell.rings == 2)
    quiet(fake_server)
    assert len(fake_server.reports) == reports + 1  # one report, sent for the ring


def test_without_the_doorbell_the_stop_waits_for_the_next_report(fake_server, idle_link):
    """The control for the test above: the same link, no doorbell, hears nothing."""
    fake_server.doorbell, fake_server.wait_s = True, 30.0
    link = idle_link(doorbell=False)
    link.submit(sample(0))
    wait_until(lambda: link.latest_answer is not None)
    fake_server.command(stop=True)
    time.sleep(1.0)
    assert link.latest_answer["stop"] is False and fake_server.waits == 0


def test_a_wait_that_ends_with_nothing_new_does_not_ring(fake_server, idle_link):
    fake_server.doorbell, fake_server.wait_s = True, 0.1
    link = idle_link()
    first_report(fake_server, link)
    reports = len(fake_server.reports)
    wait_until(lambda: fake_server.waits >= 4)
    assert link.doorbell.rings == 1 and len(fake_server.reports) == reports


def test_a_server_without_the_doorbell_leaves_the_reports_to_bring_commands(
    fake_server, idle_link, monkeypatch
):
    monkeypatch.setattr(agents.doorbell, "NO_DOORBELL_S", 0.5)
    link = idle_link()  # the fake answers the wait with 404
    wait_until(lambda: link.doorbell is not None and not link.doorbell.serving)
    link.submit(sample(0))
    wait_until(lambda: link.latest_answer is not None)
    fake_server.stop = True
    link.submit(sample(1))
    wait_until(lambda: link.latest_answer["stop"] is True)
    fake_server.doorbell = True  # the server gets one (a proxy mid-deploy said 404)
    wait_until(lambda: link.doorbell.serving and link.doorbell.rings == 1)


def test_an_unchanged_answer_that_comes_at_once_is_not_asked_again_at_once(fake_server, idle_link):
    fake_server.doorbell, fake_server.wait_s = True, 0.0
    idle_link()
    wait_until(lambda: fake_server.waits >= 2)
    time.sleep(2.0)
    assert fake_server.waits <= 5  # about one a second, not a tight loop


def test_a_doorbell_that_cannot_reach_the_server_backs_off(tmp_path):
    buffer = SampleBuffer(str(tmp_path / "buffer.sqlite3"))
    link = Link("http://127.0.0.1:9", "k", VirtualClock(), buffer=buffer).start()
    try:
        wait_until(lambda: link.doorbell.backoff.current_s >= 2.0)
        assert link.doorbell.serving and link.doorbell.rings == 0
    finally:
        link.close()


def test_closing_the_link_ends_a_doorbell_in_the_middle_of_its_wait(fake_server, idle_link):
    fake_server.doorbell, fake_server.wait_s, fake_server.keep_alive = True, 30.0, True
    link = idle_link()
    first_report(fake_server, link)
    waits = fake_server.waits
    link.close()
    link.doorbell.join(timeout_s=5.0)  # not the 30 s the server would hold it
    assert not link.doorbell._thread.is_alive()
    assert fake_server.waits == waits  # and no new wait on a fresh connection
