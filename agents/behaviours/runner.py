"""The agent loop: one fixed-step tick for hardware, m2m, server answers and behaviour.

Everything a behaviour sees happens on this one thread, so behaviours need no
locks: the link's HTTP thread only leaves `latest_answer` for the loop to pick
up, and m2m datagrams are polled here. The step is in virtual seconds; the
loop sleeps `tick_s / speedup` of real time between steps.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from pathlib import Path
from typing import Any

from agents.behaviours.base import Behaviour
from agents.clock import Clock
from agents.link import Link
from agents.m2m import M2MSocket
from agents.protocol import iso_utc

log = logging.getLogger("agents.runner")

MAX_CATCH_UP_S = 1.0  # behind by more than this (a starved CPU): skip, don't spiral


class AgentRunner:
    def __init__(
        self,
        behaviour: Behaviour,
        link: Link,
        m2m: M2MSocket,
        clock: Clock,
        hardware: Any = None,
        tick_s: float = 0.05,
        camera_every_s: float | None = None,
        stats_path: str | None = None,
    ) -> None:
        self.behaviour = behaviour
        self.link = link
        self.m2m = m2m
        self.clock = clock
        self.hardware = hardware
        self.tick_s = tick_s
        self.camera_every_s = camera_every_s
        self.stats_path = Path(stats_path) if stats_path else None
        self.crashes = 0
        self.ticks = 0
        self._answers_seen = 0
        self._next_sample_at = 0.0
        self._next_frame_at = 0.0
        self._next_stats_at = 0.0
        self._last_signature: tuple[Any, ...] = ()

    def run(self, stop: threading.Event) -> None:
        target = self.clock.now()
        while not stop.is_set():
            self.tick()
            target += self.tick_s
            lag_s = self.clock.now() - target
            if lag_s > MAX_CATCH_UP_S:
                target = self.clock.now()
            elif lag_s < 0:
                stop.wait(-lag_s / self.clock.speedup)
        self.write_stats()

    def tick(self) -> None:
        self.ticks += 1
        if self.hardware is not None and hasattr(self.hardware, "step"):
            self.hardware.step(self.tick_s)
        for message in self.m2m.poll():
            self._guarded(self.behaviour.on_message, message)
        if self.link.answer_count != self._answers_seen and self.link.latest_answer:
            self._answers_seen = self.link.answer_count
            self._guarded(self.behaviour.on_answer, self.link.latest_answer)
        self._guarded(self.behaviour.tick, self.tick_s, self.link.seconds_since_answer())
        now = self.clock.now()
        self._maybe_sample(now)
        self._maybe_frame(now)
        if time.monotonic() >= self._next_stats_at:
            self._next_stats_at = time.monotonic() + 0.5
            self.write_stats()

    def _guarded(self, handler: Any, *args: Any) -> None:
        """A bug in one handler must not kill the vehicle's loop; it must stop it safely."""
        try:
            handler(*args)
        except Exception:
            self.crashes += 1
            log.exception(
                "%s: handler %s failed; holding still",
                self.behaviour.kind,
                getattr(handler, "__name__", handler),
            )
            drive = getattr(self.hardware, "drive", None)
            if drive is not None:
                drive.command(0.0, 0.0)

    def _report_interval_s(self) -> float:
        config = (self.link.latest_answer or {}).get("config") or {}
        if self.behaviour.moving:
            return float(config.get("report_interval_moving_s") or 0.2)
        return float(config.get("report_interval_idle_s") or 1.0)

    def _maybe_sample(self, now: float) -> None:
        sample = self.behaviour.sample()
        signature = _signature(sample)
        # A change of state (or of why it holds) is reported at once, not at the next
        # interval: the farmer, and a test measuring a halt, see it within one tick.
        # Due within half a step counts as due: steps wake a little late, and by varying
        # amounts, so "0.2 s since the last" would often miss by a hair and wait a whole
        # step more (a 50 ms step made 5 Hz into 4.4 Hz); this keeps the rate exact.
        if now + self.tick_s / 2 < self._next_sample_at and signature == self._last_signature:
            return
        self._last_signature = signature
        # The idle interval is capped at 1 s: the protocol's liveness floor.
        self._next_sample_at = now + min(1.0, self._report_interval_s())
        sample["t"] = iso_utc(self.clock.wall())
        sample.setdefault("extras", {})["m2m_dropped"] = self.m2m.dropped_total
        self.link.submit(sample)

    def _maybe_frame(self, now: float) -> None:
        camera = getattr(self.hardware, "camera", None)
        if camera is None or self.camera_every_s is None or now < self._next_frame_at:
            return
        self._next_frame_at = now + self.camera_every_s
        caption = f"{iso_utc(self.clock.wall())}  {self.behaviour.state}"
        self.link.send_camera_frame(camera.frame_jpeg(caption))

    def stats(self) -> dict[str, Any]:
        link = self.link.stats
        return {
            "kind": self.behaviour.kind,
            "state": self.behaviour.state,
            "boot_id": self.link.boot_id,
            "produced": link.produced,
            "buffered": self.link.buffer.count(),
            "buffer_dropped": self.link.buffer.dropped,
            "posts_ok": link.posts_ok,
            "posts_failed": link.posts_failed,
            "set_aside": self.link.buffer.set_aside_count(),
            "frames_sent": link.frames_sent,
            "m2m_received": self.m2m.received,
            "m2m_dropped": dict(self.m2m.dropped),
            "crashes": self.crashes,
            "ticks": self.ticks,
            "virtual_s": round(self.clock.now(), 3),
        }

    def write_stats(self) -> None:
        if self.stats_path is None:
            return
        tmp = self.stats_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.stats()))
        tmp.replace(self.stats_path)  # atomic: a reader never sees half a file


def _signature(sample: dict[str, Any]) -> tuple[Any, ...]:
    extras = sample.get("extras") or {}
    return (
        sample.get("state"),
        extras.get("reason"),
        extras.get("waiting_for_leader"),
        extras.get("charge_phase"),
        extras.get("waiting"),
    )
