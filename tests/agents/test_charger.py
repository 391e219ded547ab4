"""The charging station's state machine, transition by transition, over real UDP."""

import time

import pytest

from agents.behaviours.base import TransitionRefused
from agents.behaviours.charger import (
    AT_WALL,
    MOVING_TO_ROBOT,
    PLUGGED,
    PLUGGING,
    RETURNING_CABLE,
    UNPLUGGING,
    ChargerBehaviour,
)
from agents.clock import ManualClock
from agents.m2m import M2MSocket
from tests.agents.helpers import StatusRecorder, answer, directive

STATION = (60.8707, 10.6110)


class Rig:
    def __init__(self) -> None:
        self.clock = ManualClock()
        self.sock = M2MSocket("ACS")
        self.status = StatusRecorder()
        self.station = ChargerBehaviour(
            "ACS", self.sock, self.status, self.clock.now, lat=STATION[0], lon=STATION[1]
        )
        self.robots: dict[str, M2MSocket] = {}

    def robot(self, name: str) -> M2MSocket:
        if name not in self.robots:
            self.robots[name] = M2MSocket(name)
        return self.robots[name]

    def ask(self, name: str, kind: str, request_id: str = "r1", **fields) -> None:
        self.robot(name).send(
            self.sock.address, kind, request_id=request_id, lat=STATION[0], lon=STATION[1], **fields
        )
        self.pump()

    def pump(self) -> None:
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            messages = self.sock.poll()
            for message in messages:
                self.station.on_message(message)
            if messages:
                return
            time.sleep(0.002)

    def run(self, seconds: float, dt: float = 0.1) -> None:
        for _ in range(round(seconds / dt)):
            self.clock.advance(dt)
            self.station.tick(dt, 0.0)

    def heard(self, name: str, timeout_s: float = 5.0) -> list:
        """What the station has said to `name` since last asked: at least one message,
        unless none comes within `timeout_s`."""
        sock, got = self.robot(name), []
        deadline = time.monotonic() + timeout_s
        while not got and time.monotonic() < deadline:
            got = sock.poll()
            if not got:
                time.sleep(0.002)
        return [(m.type, m.body) for m in got + sock.poll()]

    def close(self) -> None:
        for sock in [self.sock, *self.robots.values()]:
            sock.close()


@pytest.fixture
def rig():
    rig = Rig()
    yield rig
    rig.close()


def test_a_full_cycle_goes_through_every_state_and_answers_the_robot(rig):
    rig.ask("Alsvinn", "plug_request")
    assert rig.station.state == MOVING_TO_ROBOT
    assert [kind for kind, _ in rig.heard("Alsvinn")] == ["busy"]
    rig.run(4.0)
    assert rig.station.state == PLUGGING
    rig.run(2.0)
    assert rig.station.state == PLUGGED
    assert "plugged" in [kind for kind, _ in rig.heard("Alsvinn")]
    rig.ask("Alsvinn", "unplug_request", request_id="r2")
    assert rig.station.state == UNPLUGGING
    rig.run(2.0)
    assert rig.station.state == RETURNING_CABLE
    unplugged = [body for kind, body in rig.heard("Alsvinn") if kind == "unplugged"]
    assert unplugged and unplugged[0]["request_id"] == "r2"
    rig.run(4.0)
    assert rig.station.state == AT_WALL
    assert [t.target for t in rig.station.history] == [
        MOVING_TO_ROBOT,
        PLUGGING,
        PLUGGED,
        UNPLUGGING,
        RETURNING_CABLE,
        AT_WALL,
    ]


def test_the_first_answer_to_a_plug_request_is_busy_on_my_way(rig):
    rig.ask("Alsvinn", "plug_request")
    kinds = rig.heard("Alsvinn")
    assert kinds[0][0] == "busy" and kinds[0][1]["queue_position"] == 0
    assert kinds[0][1]["request_id"] == "r1"


def test_a_repeated_plug_request_once_plugged_is_answered_plugged(rig):
    rig.ask("Alsvinn", "plug_request")
    rig.run(6.0)
    rig.heard("Alsvinn")
    rig.ask("Alsvinn", "plug_request", request_id="r1")
    assert [kind for kind, _ in rig.heard("Alsvinn")] == ["plugged"]


def test_one_robot_at_a_time_and_the_others_queue(rig):
    rig.ask("Alsvinn", "plug_request")
    rig.ask("Rimfakse", "plug_request", request_id="q1")
    assert rig.heard("Rimfakse")[-1][1]["queue_position"] == 1
    rig.ask("Rimfakse", "plug_request", request_id="q1")  # asking again keeps its place
    assert rig.station.sample()["extras"]["queue"] == ["Rimfakse"]
    rig.run(6.0)
    rig.ask("Alsvinn", "unplug_request", request_id="r2")
    rig.run(6.1)
    assert rig.station.state == MOVING_TO_ROBOT and rig.station.serving.name == "Rimfakse"
    rig.run(6.0)
    assert "plugged" in [kind for kind, _ in rig.heard("Rimfakse")]


def test_unplug_while_nothing_is_plugged_is_refused_with_a_clear_message(rig):
    rig.station.on_answer(answer(directive(7, "unplug_cable", {})))
    assert rig.station.state == AT_WALL
    last = rig.status.last(7)
    assert last["status"] == "failed" and last["message"] == "cannot unplug: nothing is plugged"


def test_unplug_while_the_cable_is_on_its_way_is_refused(rig):
    rig.ask("Alsvinn", "plug_request")
    rig.station.on_answer(answer(directive(8, "unplug_cable", {})))
    assert rig.status.last(8)["message"] == "cannot unplug: the cable is moving to robot"
    assert rig.station.state == MOVING_TO_ROBOT


def test_the_farmers_plug_and_unplug_override_the_automatic_flow(rig):
    robot = rig.robot("Alsvinn")
    params = {"robot_id": 2, "robot_name": "Alsvinn", "robot_m2m": robot.endpoint}
    rig.station.on_answer(answer(directive(9, "plug_cable", params)))
    assert rig.station.state == MOVING_TO_ROBOT
    rig.run(6.0)
    assert rig.station.state == PLUGGED and rig.status.statuses(9) == ["running", "succeeded"]
    assert [kind for kind, _ in rig.heard("Alsvinn")] == ["plugged"]
    rig.station.on_answer(answer(directive(10, "unplug_cable", {})))
    rig.run(2.0)
    assert rig.station.state == RETURNING_CABLE
    assert rig.status.statuses(10) == ["running", "succeeded"]
    assert [kind for kind, _ in rig.heard("Alsvinn")] == ["unplugged"]


def test_plug_is_refused_while_another_robot_holds_the_cable(rig):
    rig.ask("Alsvinn", "plug_request")
    params = {"robot_name": "Rimfakse", "robot_m2m": None}
    rig.station.on_answer(answer(directive(11, "plug_cable", params)))
    assert "cable is busy" in rig.status.last(11)["message"]


def test_stop_holds_the_arm_still_until_lifted(rig):
    rig.ask("Alsvinn", "plug_request")
    rig.station.on_answer(answer(stop=True))
    rig.run(10.0)
    assert rig.station.state == MOVING_TO_ROBOT
    assert rig.station.sample()["extras"]["stopped"] is True
    rig.station.on_answer(answer(stop=False))
    rig.run(4.0)
    assert rig.station.state == PLUGGING


def test_a_robot_too_far_away_gets_an_error(rig):
    rig.robot("Alsvinn").send(
        rig.sock.address, "plug_request", request_id="far", lat=STATION[0] + 0.01, lon=STATION[1]
    )
    rig.pump()
    kind, body = rig.heard("Alsvinn")[0]
    assert kind == "error" and "too far" in body["message"]
    assert rig.station.state == AT_WALL


def test_an_unplug_request_from_a_robot_not_plugged_gets_an_error(rig):
    rig.ask("Stranger", "unplug_request")
    kind, body = rig.heard("Stranger")[0]
    assert kind == "error" and body["message"] == "cannot unplug: nothing is plugged into Stranger"


def test_a_repeated_unplug_request_after_unplugging_is_answered_again(rig):
    rig.ask("Alsvinn", "plug_request")
    rig.run(6.0)
    rig.ask("Alsvinn", "unplug_request", request_id="u1")
    rig.run(6.1)
    rig.heard("Alsvinn")
    rig.ask("Alsvinn", "unplug_request", request_id="u1")
    assert [kind for kind, _ in rig.heard("Alsvinn")] == ["unplugged"]


def test_the_transition_table_refuses_a_jump(rig):
    with pytest.raises(TransitionRefused, match="cannot go from at_wall to plugged"):
        rig.station.go(PLUGGED, "test")
    assert rig.station.state == AT_WALL


def test_a_directive_for_another_vehicle_kind_is_refused(rig):
    rig.station.on_answer(answer(directive(12, "follow_waypoints", {"waypoints": []})))
    assert rig.status.last(12)["status"] == "failed"
    assert "cannot do 'follow_waypoints'" in rig.status.last(12)["message"]
