"""The link against a tiny fake server that follows docs/protocol.md."""

import time

import pytest

from agents.clock import VirtualClock
from agents.link import Backoff, Link, SampleBuffer
from agents.protocol import iso_utc
from tests.agents.fake_server import FakeFleetServer
from tests.agents.test_directives import directive
from tests.waiting import wait_until


def sample(i: int) -> dict:
    return {
        "t": iso_utc(time.time()),
        "lat": 60.87,
        "lon": 10.61,
        "heading": 0.0,
        "speed": 0.0,
        "battery": 80.0,
        "state": "idle",
        "extras": {"i": i},
    }


def make_link(server: FakeFleetServer, tmp_path, doorbell: bool = False, **kwargs) -> Link:
    """A link; its doorbell is tested in tests/agents/test_doorbell.py."""
    buffer = SampleBuffer(str(tmp_path / "buffer.sqlite3"), **kwargs)
    return Link(server.url, server.key, VirtualClock(), buffer=buffer, doorbell=doorbell).start()


def test_samples_reach_the_server_with_boot_id_and_increasing_seq(fake_server, tmp_path):
    link = make_link(fake_server, tmp_path)
    try:
        for i in range(20):
            link.submit(sample(i))
        wait_until(lambda: len(fake_server.samples) == 20)
        stored = fake_server.samples_in_order()
        assert [s["seq"] for s in stored] == list(range(20))
        assert {s["_boot"] for s in stored} == {link.boot_id}
        wait_until(lambda: link.buffer.count() == 0)  # removed once the answer is read
        assert fake_server.duplicates == 0
    finally:
        link.close()


def test_nothing_is_lost_while_the_server_is_away_and_the_oldest_go_first(fake_server, tmp_path):
    link = make_link(fake_server, tmp_path)
    try:
        for i in range(5):
            link.submit(sample(i))
        wait_until(lambda: len(fake_server.samples) == 5 and link.buffer.count() == 0)
        fake_server.go_away()
        for i in range(5, 205):
            link.submit(sample(i))
        wait_until(lambda: link.stats.posts_failed >= 2)
        assert link.buffer.count() == 200  # kept on disk meanwhile
        reports_before = len(fake_server.reports)
        fake_server.start()  # back on the same port
        wait_until(lambda: len(fake_server.samples) == 205)
        wait_until(lambda: link.buffer.count() == 0)
        assert link.stats.produced == 205 and fake_server.duplicates == 0
        arrival = [s["seq"] for r in fake_server.reports[reports_before:] for s in r["samples"]]
        assert arrival == sorted(arrival) and arrival[0] == 5  # oldest first
        assert max(len(r["samples"]) for r in fake_server.reports) <= 50  # in batches
        assert link.seconds_since_answer() < 5.0
    finally:
        link.close()


def test_the_buffer_is_bounded_and_drops_the_oldest_first(tmp_path):
    buffer = SampleBuffer(str(tmp_path / "b.sqlite3"), capacity=10)
    for seq in range(15):
        buffer.put("boot-a", {"seq": seq})
    assert buffer.count() == 10 and buffer.dropped == 5
    boot, _, batch = buffer.oldest_batch()
    assert boot == "boot-a" and [s["seq"] for s in batch] == list(range(5, 15))


def test_the_buffer_survives_an_agent_restart_and_keeps_boots_apart(tmp_path):
    path = str(tmp_path / "b.sqlite3")
    first = SampleBuffer(path)
    first.put("boot-old", {"seq": 7})
    first.close()
    second = SampleBuffer(path)
    second.put("boot-new", {"seq": 0})
    boot, ids, batch = second.oldest_batch()
    assert boot == "boot-old" and [s["seq"] for s in batch] == [7]
    second.remove(ids)
    assert second.oldest_batch()[0] == "boot-new"


def test_a_sample_put_twice_is_kept_once(tmp_path):
    buffer = SampleBuffer(str(tmp_path / "b.sqlite3"))
    buffer.put("boot-a", {"seq": 1})
    buffer.put("boot-a", {"seq": 1})
    assert buffer.count() == 1


def test_task_status_travels_with_reports_and_a_terminal_one_is_delivered(fake_server, tmp_path):
    link = make_link(fake_server, tmp_path)
    try:
        link.report_task_status(12, 3, "running", 0.5)
        link.report_task_status(12, 3, "succeeded", 1.2)
        wait_until(lambda: any(s["status"] == "succeeded" for s in fake_server.task_status))
        final = [s for s in fake_server.task_status if s["status"] == "succeeded"][0]
        assert final == {
            "task_id": 12,
            "revision": 3,
            "status": "succeeded",
            "progress": 1.0,
            "message": "",
        }
    finally:
        link.close()


def test_the_answer_carries_directive_and_stop_back(fake_server, tmp_path):
    fake_server.stop = True
    fake_server.directive = directive(1, 1)
    link = make_link(fake_server, tmp_path)
    try:
        assert link.seconds_since_answer() == float("inf")
        link.submit(sample(0))
        wait_until(lambda: link.latest_answer is not None)
        assert link.latest_answer["stop"] is True
        assert link.latest_answer["directive"]["task_id"] == 1
    finally:
        link.close()


def test_a_wrong_key_keeps_the_samples(fake_server, tmp_path):
    buffer = SampleBuffer(str(tmp_path / "b.sqlite3"))
    link = Link(fake_server.url, "not-the-key", VirtualClock(), buffer=buffer).start()
    try:
        link.submit(sample(0))
        wait_until(lambda: link.stats.posts_failed >= 1)
        assert buffer.count() == 1 and "401" in link.stats.last_error
    finally:
        link.close()


def test_camera_frames_are_posted_as_jpeg(fake_server, tmp_path):
    link = make_link(fake_server, tmp_path)
    try:
        link.send_camera_frame(b"\xff\xd8fake-jpeg\xff\xd9")
        wait_until(lambda: len(fake_server.frames) == 1)
        assert fake_server.frames[0].startswith(b"\xff\xd8")
    finally:
        link.close()


def test_back_off_doubles_up_to_a_ceiling_and_resets():
    backoff = Backoff(first_s=0.2, max_s=1.0)
    steps = []
    for _ in range(5):
        backoff.fail()
        steps.append(backoff.current_s)
    assert steps == pytest.approx([0.2, 0.4, 0.8, 1.0, 1.0])
    backoff.reset()
    assert 0.1 <= backoff.fail() <= 0.2


def test_an_answer_that_is_not_json_keeps_the_samples_and_the_link_alive(fake_server, tmp_path):
    fake_server.broken_answers = 3
    link = make_link(fake_server, tmp_path)
    try:
        link.submit(sample(0))
        wait_until(lambda: len(fake_server.samples) == 1 and link.buffer.count() == 0)
        assert link.stats.posts_failed == 3 and link.latest_answer is not None
    finally:
        link.close()


def test_reports_share_one_kept_alive_connection(fake_server, tmp_path):
    fake_server.keep_alive = True
    link = make_link(fake_server, tmp_path)
    try:
        for i in range(10):
            link.submit(sample(i))
            wait_until(lambda i=i: len(fake_server.samples) == i + 1)
        link.send_camera_frame(b"\xff\xd8fake-jpeg\xff\xd9")
        wait_until(lambda: len(fake_server.frames) == 1)
        assert len(fake_server.reports) >= 10 and fake_server.connections == 1
        assert link.stats.posts_failed == 0
    finally:
        link.close()


def test_a_connection_the_server_dropped_while_idle_is_replaced_without_a_failure(
    fake_server, tmp_path
):
    fake_server.keep_alive = True
    link = make_link(fake_server, tmp_path)
    try:
        link.submit(sample(0))
        wait_until(lambda: len(fake_server.samples) == 1)
        fake_server.close_idle_connections()  # a keep-alive timeout on the server's side
        link.submit(sample(1))
        wait_until(lambda: len(fake_server.samples) == 2)
        assert fake_server.connections == 2 and link.stats.posts_failed == 0
        assert fake_server.duplicates == 0
    finally:
        link.close()


def test_a_server_error_keeps_the_samples_and_the_link_retries(fake_server, tmp_path):
    fake_server.failures = [503, 500, 502]
    link = make_link(fake_server, tmp_path)
    try:
        link.submit(sample(0))
        wait_until(lambda: len(fake_server.samples) == 1 and link.buffer.count() == 0)
        assert link.stats.posts_failed == 3 and "502" in link.stats.last_error
        assert link.backoff.current_s == 0.0  # reset by the answer that came through
    finally:
        link.close()


def test_a_server_that_does_not_answer_in_time_is_given_up_on_and_tried_again(
    fake_server, tmp_path
):
    fake_server.stalls, fake_server.stall_s = 1, 1.5
    buffer = SampleBuffer(str(tmp_path / "b.sqlite3"))
    link = Link(fake_server.url, fake_server.key, VirtualClock(), buffer=buffer, timeout_s=0.3)
    link.start()
    try:
        link.submit(sample(0))
        wait_until(lambda: link.stats.posts_failed == 1)
        assert buffer.count() == 1 and "timed out" in link.stats.last_error
        wait_until(lambda: len(fake_server.samples) == 1 and buffer.count() == 0)
    finally:
        link.close()


def test_a_refused_connection_backs_off_and_never_ends_the_sender(tmp_path):
    server = FakeFleetServer().start()
    url, key = server.url, server.key
    server.go_away()  # nothing listens on the port now: every connect is refused
    link = Link(url, key, VirtualClock(), buffer=SampleBuffer(str(tmp_path / "b.sqlite3")))
    link.start()
    try:
        link.submit(sample(0))
        wait_until(lambda: link.stats.posts_failed >= 3)
        assert link.backoff.current_s >= 0.8 and link._thread.is_alive()
        assert "refused" in link.stats.last_error.lower()
        server.start()  # back on the same port
        wait_until(lambda: len(server.samples) == 1)
    finally:
        link.close()
        server.go_away()


def test_a_server_behind_a_path_is_posted_to_under_that_path(fake_server, tmp_path):
    fake_server.prefix = "/fleet"
    link = Link(
        fake_server.url + "/fleet/",
        fake_server.key,
        VirtualClock(),
        buffer=SampleBuffer(str(tmp_path / "b.sqlite3")),
    ).start()
    try:
        link.submit(sample(0))
        wait_until(lambda: len(fake_server.samples) == 1)
        assert link.stats.posts_failed == 0
    finally:
        link.close()


def test_a_server_url_that_is_not_http_is_refused_at_once():
    with pytest.raises(ValueError, match="http:// or https://"):
        Link("127.0.0.1:8000", "k", VirtualClock())
