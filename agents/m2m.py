"""Vehicle to vehicle over UDP: the leader's pose stream and the charging protocol.

Every datagram is one JSON object `{"v": 1, "type", "from", "seq", "t", ...}`
(docs/protocol.md, "Vehicle to vehicle"). Anything else (bad JSON, another
version, an unknown type, missing fields) is dropped and counted by reason;
nothing a neighbour sends can crash an agent.

`t` is the sender's wall clock. A follower turns it into the pose's age with
the clock offset it measures over the same stream (agents.clock_offset): each
pose echoes the follower's last `subscribe` (`sync`: its `t`, and when the
leader heard it). A pose from the future or older than the link timeout is
dropped and counted ("future", "stale"), like a malformed datagram.
"""

from __future__ import annotations

import json
import logging
import math
import secrets
import socket
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Protocol

from agents.clock_offset import ClockOffset

log = logging.getLogger(__name__)

VERSION = 1
MAX_DATAGRAM = 8192
Address = tuple[str, int]

POSE_INTERVAL_S = 0.1  # 10 Hz
# A follower asks twice a second and the leader keeps it for 5 s: on a link that loses
# one datagram in five, asking once a second with a 3 s memory lost the stream for a
# second or more about once every two minutes (three lost subscribes in a row).
SUBSCRIBE_INTERVAL_S = 0.5
SUBSCRIBER_TTL_S = 5.0
LEADER_TIMEOUT_S = 1.0
# A pose stamped later than now by more than this is from the future: the offset
# estimate is good to a few hundredths of a second on a sound link.
FUTURE_TOLERANCE_S = 0.1
RESYNC_INTERVAL_S = 0.25  # subscribe this often while the clock offset is unknown
REQUEST_RETRY_S = 0.5
REQUEST_TIMEOUT_S = 10.0

_NUMBER = (int, float)
# Required fields per type; values are the accepted Python types.
SCHEMAS: dict[str, dict[str, tuple[type, ...]]] = {
    "subscribe": {},
    "pose": {
        "lat": _NUMBER,
        "lon": _NUMBER,
        "heading": _NUMBER,
        "speed": _NUMBER,
        "yaw_rate": _NUMBER,
        "in_field": (bool,),
    },
    "plug_request": {"request_id": (str,)},
    "unplug_request": {"request_id": (str,)},
    "plugged": {},
    "unplugged": {},
    "busy": {"queue_position": (int,)},
    "error": {"message": (str,)},
}


# Optional fields, checked when present.
OPTIONAL: dict[str, dict[str, tuple[type, ...]]] = {"pose": {"sync": (list,)}}


@dataclass(frozen=True)
class Message:
    type: str
    sender: str
    seq: int
    t: float
    body: dict[str, Any]
    addr: Address
    received_at: float = 0.0  # the receiver's wall clock when it read the datagram


def endpoint_address(endpoint: dict[str, Any] | None) -> Address | None:
    """A protocol endpoint `{"host", "port"}` -> a socket address, or None."""
    if not endpoint or not endpoint.get("host") or not endpoint.get("port"):
        return None
    return str(endpoint["host"]), int(endpoint["port"])


def parse_address(text: str) -> Address:
    host, _, port = text.rpartition(":")
    return host or "127.0.0.1", int(port)


def encode(sender: str, seq: int, t: float, kind: str, fields: dict[str, Any]) -> bytes:
    body = {"v": VERSION, "type": kind, "from": sender, "seq": seq, "t": round(t, 3), **fields}
    return json.dumps(body).encode()


def _finite_number(value: Any) -> bool:
    return isinstance(value, _NUMBER) and not isinstance(value, bool) and math.isfinite(value)


def decode(data: bytes, addr: Address, received_at: float = 0.0) -> tuple[Message | None, str]:
    """A datagram -> (message, "") or (None, why it was dropped)."""
    try:
        body = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        return None, "malformed"
    if not isinstance(body, dict):
        return None, "malformed"
    if body.get("v") != VERSION:
        return None, "version"
    kind = body.get("type")
    if kind not in SCHEMAS:
        return None, "type"
    seq, t, sender = body.get("seq"), body.get("t"), body.get("from")
    if not isinstance(seq, int) or isinstance(seq, bool) or not isinstance(sender, str):
        return None, "malformed"
    if not isinstance(t, _NUMBER) or isinstance(t, bool) or not math.isfinite(t):
        return None, "malformed"
    for name, types in SCHEMAS[kind].items():
        value = body.get(name)
        if not isinstance(value, types) or (types is _NUMBER and isinstance(value, bool)):
            return None, "malformed"
        if isinstance(value, float) and not math.isfinite(value):
            return None, "malformed"
    sync = body.get("sync") if "sync" in OPTIONAL.get(kind, {}) else None
    if sync is not None and not (
        isinstance(sync, list) and len(sync) == 2 and all(_finite_number(v) for v in sync)
    ):
        return None, "malformed"
    return Message(kind, sender, seq, float(t), body, addr, received_at), ""


class M2MSocket:
    """A non-blocking UDP socket speaking version 1 of the m2m protocol."""

    def __init__(
        self,
        name: str,
        host: str = "127.0.0.1",
        port: int = 0,
        wall: Any = None,
        speedup: float = 1.0,
    ) -> None:
        self.name = name
        self._wall = wall or time.time
        # Virtual seconds per wall second (a simulated fleet's --speedup): a pose's age
        # on the wall clock is this many seconds of the agent's own time.
        self.speedup = speedup
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.setblocking(False)
        self._seq = 0
        self.received = 0
        self.dropped: Counter[str] = Counter()
        self.send_errors = 0

    def wall(self) -> float:
        """The clock this socket stamps `t` with (unix seconds)."""
        return float(self._wall())

    @property
    def address(self) -> Address:
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def endpoint(self) -> dict[str, Any]:
        host, port = self.address
        return {"host": host, "port": port}

    def send(self, addr: Address, kind: str, **fields: Any) -> None:
        self._seq += 1
        data = encode(self.name, self._seq, self.wall(), kind, fields)
        try:
            self._sock.sendto(data, addr)
        except OSError as exc:  # no route, port unreachable (ICMP) ...: UDP is best effort
            self.send_errors += 1
            log.debug("m2m send to %s failed: %s", addr, exc)

    def poll(self) -> list[Message]:
        """Every datagram waiting now, decoded; the rest are counted and dropped."""
        messages: list[Message] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return messages
            except ConnectionRefusedError:  # an earlier send's ICMP "port unreachable"
                continue
            except OSError as exc:  # anything else: try again next tick, never spin here
                log.warning("m2m receive failed: %s", exc)
                return messages
            message, reason = decode(data, (str(addr[0]), int(addr[1])), self.wall())
            if message is None:
                self.dropped[reason] += 1
                continue
            self.received += 1
            messages.append(message)

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())

    def close(self) -> None:
        self._sock.close()


# --- pose stream -------------------------------------------------------------------


class Port(Protocol):
    """What the pose stream and the charging client need of a socket (a simulated
    network in the scenarios offers the same)."""

    name: str
    speedup: float
    dropped: Counter[str]

    def wall(self) -> float: ...

    def send(self, addr: Address, kind: str, **fields: Any) -> None: ...


@dataclass
class PoseStreamer:
    """The leader side: 10 Hz poses to every follower heard from in the last 5 s.

    Each pose echoes the follower's last subscribe (its `t`, and our clock when
    we heard it), so the follower can measure the offset between our clocks.
    """

    sock: Port
    subscribers: dict[Address, float] = field(default_factory=dict)  # addr -> last heard
    _last_sent: float = -math.inf
    _sync: dict[Address, list[float]] = field(default_factory=dict)

    def handle(self, message: Message, now: float) -> bool:
        if message.type != "subscribe":
            return False
        if message.addr not in self.subscribers:
            log.info("follower %s subscribed from %s", message.sender, message.addr)
        self.subscribers[message.addr] = now
        self._sync[message.addr] = [message.t, round(message.received_at, 3)]
        return True

    def tick(self, now: float, pose: dict[str, Any], step_s: float = 0.0) -> None:
        """Send if due; `step_s` is the caller's loop step. Due within half a step counts
        as due, so a step that wakes a little late never costs a pose a whole step."""
        if now - self._last_sent < POSE_INTERVAL_S - step_s / 2 - 1e-9:
            return
        self._last_sent = now
        for addr, heard in list(self.subscribers.items()):
            if now - heard > SUBSCRIBER_TTL_S:
                del self.subscribers[addr]
                self._sync.pop(addr, None)
                continue
            self.sock.send(addr, "pose", **pose, sync=self._sync[addr])


@dataclass(frozen=True)
class LeaderPose:
    lat: float
    lon: float
    heading_deg: float  # true, as on the wire
    speed_mps: float
    yaw_rate_rps: float
    in_field: bool
    received_at: float  # the follower's clock (virtual seconds) when it was read
    taken_at: float  # the follower's clock when the leader took it


class LeaderLink:
    """The follower side: subscribes twice a second, keeps the freshest pose and its age.

    A pose's age comes from its `t` and the clock offset measured over the
    stream; without any exchange (a leader that sends no `sync`) the clocks are
    taken to agree, as two NTP-synchronised computers do to a few milliseconds.
    """

    def __init__(self, sock: Port, leader: Address, timeout_s: float = LEADER_TIMEOUT_S) -> None:
        self.sock = sock
        self.leader = leader
        self.timeout_s = timeout_s
        self.latest: LeaderPose | None = None
        self.clock = ClockOffset(f"{leader[0]}:{leader[1]}")
        self._latest_seq = -1
        self._latest_sender = ""
        self._last_subscribe = -math.inf
        self._last_t1: float | None = None
        self._said_unsynced = False

    def tick(self, now: float) -> None:
        interval = SUBSCRIBE_INTERVAL_S if self.clock.settled else RESYNC_INTERVAL_S
        if now - self._last_subscribe >= interval - 1e-9:
            self._last_subscribe = now
            self.sock.send(self.leader, "subscribe")

    def handle(self, message: Message, now: float) -> bool:
        if message.type != "pose" or message.addr != self.leader:
            return False
        self._take_sync(message)
        # A leader that restarted counts seq from 1 again; otherwise older means reordered.
        if message.sender == self._latest_sender and message.seq <= self._latest_seq:
            if self._latest_seq - message.seq < 50:
                return True
        age_s = self._age_on_arrival_s(message)
        if age_s is None:
            return True
        self._latest_seq, self._latest_sender = message.seq, message.sender
        b = message.body
        self.latest = LeaderPose(
            float(b["lat"]),
            float(b["lon"]),
            float(b["heading"]),
            float(b["speed"]),
            float(b["yaw_rate"]),
            bool(b["in_field"]),
            now,
            now - age_s,
        )
        return True

    def _take_sync(self, message: Message) -> None:
        sync = message.body.get("sync")
        if sync is None or sync[0] == self._last_t1:
            return  # one exchange per subscribe: the first pose that echoes it
        self._last_t1 = float(sync[0])
        self.clock.add(float(sync[0]), float(sync[1]), message.t, message.received_at)

    def _age_on_arrival_s(self, message: Message) -> float | None:
        """How old the pose was when it arrived, in our seconds; None (and counted) when
        it must not be used: the clock offset is being re-estimated, or the pose is
        from the future or older than the link timeout."""
        offset_s = self.clock.offset_s
        if offset_s is None:
            if not self._said_unsynced:
                self._said_unsynced = True
                log.info(
                    "leader %s sends no clock exchange: taking our clocks to agree", self.leader
                )
            offset_s = 0.0
        reason = ""
        age_wall_s = message.received_at - (message.t - offset_s)
        if self.clock.offset_s is not None and not self.clock.settled:
            reason = "clock"
        elif age_wall_s < -FUTURE_TOLERANCE_S:
            reason = "future"
        elif age_wall_s * self.sock.speedup > self.timeout_s:
            reason = "stale"
        if reason:
            self.sock.dropped[reason] += 1
            return None
        return max(age_wall_s, 0.0) * self.sock.speedup

    def age_s(self, now: float) -> float:
        """How old the latest pose is now (infinite without one)."""
        return math.inf if self.latest is None else now - self.latest.taken_at

    def fresh(self, now: float) -> LeaderPose | None:
        """The latest pose if it is younger than the link timeout, else None."""
        if self.latest is None or self.age_s(now) > self.timeout_s:
            return None
        return self.latest


# --- charging protocol (robot side) ------------------------------------------------


@dataclass
class PendingRequest:
    kind: str
    request_id: str
    first_sent: float
    last_sent: float
    deadline: float
    fields: dict[str, Any]


class ChargingClient:
    """The robot side of charging: requests retried every 0.5 s until answered.

    `busy` means "queued or on the way": the request stays open, its deadline
    renewed, and the robot keeps asking so the station knows it is still there.
    """

    ANSWERS = ("plugged", "unplugged", "busy", "error")

    def __init__(self, sock: Port, station: Address, timeout_s: float = REQUEST_TIMEOUT_S) -> None:
        self.sock = sock
        self.station = station
        self.timeout_s = timeout_s
        self.pending: PendingRequest | None = None
        self.queue_position: int | None = None

    def request(self, kind: str, now: float, **fields: Any) -> str:
        request_id = secrets.token_hex(6)
        self.pending = PendingRequest(kind, request_id, now, now, now + self.timeout_s, fields)
        self.queue_position = None
        self.sock.send(self.station, kind, request_id=request_id, **fields)
        return request_id

    def tick(self, now: float) -> str | None:
        """Retry an open request; returns "timeout" once when it has timed out."""
        request = self.pending
        if request is None:
            return None
        if now >= request.deadline:
            self.pending = None
            return "timeout"
        if now - request.last_sent >= REQUEST_RETRY_S:
            request.last_sent = now
            self.sock.send(
                self.station, request.kind, request_id=request.request_id, **request.fields
            )
        return None

    def handle(self, message: Message, now: float) -> str | None:
        """A station answer -> its type ("plugged", "busy", ...), or None if not for us.

        Unsolicited `plugged`/`unplugged` (the farmer pressed Plug or Unplug) carry no
        request_id and are passed on too.
        """
        if message.type not in self.ANSWERS or message.addr != self.station:
            return None
        answer_to = message.body.get("request_id")
        request = self.pending
        if answer_to is not None and (request is None or answer_to != request.request_id):
            return None  # an answer to an older request we already settled
        if message.type == "busy":
            self.queue_position = int(message.body["queue_position"])
            if request is not None:
                request.deadline = now + self.timeout_s
            return "busy"
        self.pending = None
        return message.type
