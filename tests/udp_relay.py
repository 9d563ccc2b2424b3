"""A UDP relay on 127.0.0.1 that drops and delays a share of the packets.

Test helper for link faults. The client (a ground station using
``udpout://127.0.0.1:<relay.port>``) talks to the relay; the relay forwards to
``127.0.0.1:<target_port>`` (a vehicle on ``udpin://``) from a socket of its
own and sends the answers back to the client. Every packet, each way, is
dropped with probability ``drop`` or else held for ``delay_s`` (a (min, max)
range, uniform) with probability ``delay_share``, from a seeded random source.
The relay stops by itself after ``lifetime_s`` or ``cut_after_s`` (the link
going dead mid-transfer), and on :meth:`close`.
"""

from __future__ import annotations

import heapq
import itertools
import random
import selectors
import socket
import threading
import time
from dataclasses import dataclass


@dataclass
class RelayStats:
    forwarded: int = 0
    dropped: int = 0
    delayed: int = 0


class UdpRelay:
    def __init__(
        self,
        target_port: int,
        *,
        drop: float = 0.0,
        delay_share: float = 0.0,
        delay_s: tuple[float, float] = (0.05, 0.2),
        seed: int = 0,
        lifetime_s: float = 60.0,
        cut_after_s: float | None = None,
    ) -> None:
        self.target = ("127.0.0.1", int(target_port))
        self.drop = drop
        self.delay_share = delay_share
        self.delay_s = delay_s
        self.random = random.Random(seed)
        self.lifetime_s = lifetime_s
        self.cut_after_s = cut_after_s
        self.stats = RelayStats()
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self._client: tuple[str, int] | None = None
        self._queue: list = []  # (due, n, socket, data, address)
        self._n = itertools.count()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="udp relay", daemon=True)

    def start(self) -> UdpRelay:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self.front.close()
        self.back.close()

    def __enter__(self) -> UdpRelay:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _pass(self, sock: socket.socket, data: bytes, address) -> None:
        roll = self.random.random()
        if roll < self.drop:
            self.stats.dropped += 1
            return
        if self.random.random() < self.delay_share:
            self.stats.delayed += 1
            due = time.monotonic() + self.random.uniform(*self.delay_s)
            heapq.heappush(self._queue, (due, next(self._n), sock, data, address))
            return
        self.stats.forwarded += 1
        sock.sendto(data, address)

    def _run(self) -> None:
        started = time.monotonic()
        end = started + self.lifetime_s
        if self.cut_after_s is not None:
            end = min(end, started + self.cut_after_s)
        with selectors.DefaultSelector() as sel:
            sel.register(self.front, selectors.EVENT_READ)
            sel.register(self.back, selectors.EVENT_READ)
            while not self._stop.is_set():
                now = time.monotonic()
                if now >= end:
                    return  # the link is gone: nothing passes any more
                while self._queue and self._queue[0][0] <= now:
                    _, _, sock, data, address = heapq.heappop(self._queue)
                    try:
                        sock.sendto(data, address)
                    except OSError:
                        pass
                wait = min(0.05, end - now)
                if self._queue:
                    wait = max(0.0, min(wait, self._queue[0][0] - now))
                for key, _ in sel.select(wait):
                    sock = key.fileobj
                    try:
                        data, address = sock.recvfrom(65535)
                    except OSError:  # ICMP unreachable from an earlier send
                        continue
                    try:
                        if sock is self.front:
                            self._client = address
                            self._pass(self.back, data, self.target)
                        elif self._client is not None:
                            self._pass(self.front, data, self._client)
                    except OSError:
                        pass
