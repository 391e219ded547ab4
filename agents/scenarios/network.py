"""A simulated m2m network for the scenarios: latency, jitter, loss, outages, clocks.

`SimSocket` offers what the pose stream needs of an `agents.m2m.M2MSocket`
(`send`, `poll`, `wall`, `dropped`), and the datagrams are the real ones:
encoded and decoded by `agents.m2m`, stamped with the sender's own clock. Each
vehicle's clock is the simulation's time plus its own offset and drift, so the
follower has to measure the offset as it does on a real link.
"""

from __future__ import annotations

import heapq
import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.m2m import Address, Message, decode, encode


@dataclass
class LinkModel:
    """What the radio does to each datagram."""

    latency_s: float = 0.1
    jitter_s: float = 0.03  # standard deviation of the latency
    min_latency_s: float = 0.005
    loss: float = 0.2
    outages: list[tuple[float, float]] = field(default_factory=list)  # (start, end) in sim time

    def in_outage(self, t: float) -> bool:
        return any(start <= t < end for start, end in self.outages)


@dataclass
class SimNetwork:
    link: LinkModel
    rng: np.random.Generator
    now: float = 0.0
    sent: int = 0
    lost: int = 0
    # (arrival time, order sent, destination, datagram, source), soonest first
    _in_flight: list[tuple[float, int, Address, bytes, Address]] = field(default_factory=list)
    _order: int = 0

    def carry(self, src: Address, dst: Address, data: bytes) -> None:
        self.sent += 1
        if self.link.in_outage(self.now) or self.rng.random() < self.link.loss:
            self.lost += 1
            return
        delay = max(
            self.link.min_latency_s, self.rng.normal(self.link.latency_s, self.link.jitter_s)
        )
        self._order += 1
        heapq.heappush(self._in_flight, (self.now + delay, self._order, dst, data, src))

    def arrived(self, dst: Address) -> list[tuple[bytes, Address]]:
        """Datagrams for dst that have arrived by now, in arrival order."""
        keep: list[tuple[float, int, Address, bytes, Address]] = []
        out: list[tuple[float, int, Address, bytes, Address]] = []
        while self._in_flight and self._in_flight[0][0] <= self.now:
            item = heapq.heappop(self._in_flight)
            (out if item[2] == dst else keep).append(item)
        for item in keep:
            heapq.heappush(self._in_flight, item)
        return [(data, src) for _, _, _, data, src in out]


class SimSocket:
    """One vehicle's m2m socket on the simulated network, with its own clock."""

    def __init__(
        self,
        name: str,
        network: SimNetwork,
        address: Address,
        clock_offset_s: float = 0.0,
        clock_drift_ppm: float = 0.0,
    ) -> None:
        self.name = name
        self.network = network
        self.address = address
        self.clock_offset_s = clock_offset_s
        self.clock_drift = clock_drift_ppm * 1e-6
        self.speedup = 1.0
        self.dropped: Counter[str] = Counter()
        self.received = 0
        self._seq = 0

    def wall(self) -> float:
        """This vehicle's clock: unix-like seconds, off by its offset and drift."""
        return 1_797_000_000.0 + self.network.now * (1.0 + self.clock_drift) + self.clock_offset_s

    def send(self, addr: Address, kind: str, **fields: Any) -> None:
        self._seq += 1
        self.network.carry(
            self.address, addr, encode(self.name, self._seq, self.wall(), kind, fields)
        )

    def poll(self) -> list[Message]:
        messages = []
        for data, src in self.network.arrived(self.address):
            message, reason = decode(data, src, self.wall())
            if message is None:
                self.dropped[reason] += 1
                continue
            self.received += 1
            messages.append(message)
        return messages


def gauss_markov_step(value: float, dt: float, sigma: float, tau_s: float, normal: float) -> float:
    """One step of a first-order Gauss-Markov process (stationary standard deviation sigma)."""
    a = math.exp(-dt / tau_s)
    return a * value + math.sqrt(1.0 - a * a) * sigma * normal
