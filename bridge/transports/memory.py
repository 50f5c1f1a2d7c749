"""An in-memory transport: a peer answering at once, for tests and benchmarks."""
from __future__ import annotations

import collections
import threading
from typing import Callable

from .base import PeerGone


class MemoryTransport:
    """An in-memory peer for tests and benchmarks: `responder(sent_bytes) -> reply bytes`
    is called on every send, as a peer answering at once; `feed()` injects bytes directly and
    `hangup()` makes the next recv raise PeerGone."""

    def __init__(self, responder: Callable[[bytes], bytes | None] | None = None) -> None:
        self.address = "memory"
        self.responder = responder
        self._inbox: collections.deque[bytes] = collections.deque()
        self._cv = threading.Condition()
        self._connected = True
        self._hung_up = False
        self.sent: list[bytes] | None = None    # set to [] to record what the bridge sent

    @property
    def connected(self) -> bool:
        return self._connected

    def wait_peer(self, timeout: float) -> bool:
        with self._cv:
            if not self._connected:
                self._cv.wait_for(lambda: self._connected, timeout=max(0.0, timeout))
            return self._connected

    def connect(self) -> None:
        with self._cv:
            self._connected, self._hung_up = True, False
            self._cv.notify_all()

    def feed(self, data: bytes) -> None:
        with self._cv:
            self._inbox.append(data)
            self._cv.notify_all()

    def hangup(self) -> None:
        with self._cv:
            self._hung_up = True
            self._cv.notify_all()

    def recv(self, timeout: float) -> bytes:
        inbox = self._inbox
        if not inbox:
            with self._cv:
                self._cv.wait_for(lambda: self._inbox or self._hung_up, timeout=max(0.0, timeout))
        if inbox:
            return b"".join([inbox.popleft() for _ in range(len(inbox))])
        if self._hung_up:
            raise PeerGone("memory peer hung up")
        return b""

    def send(self, data: bytes) -> None:
        if self._hung_up or not self._connected:
            raise PeerGone("memory peer hung up")
        if self.sent is not None:
            self.sent.append(data)
        if self.responder is not None:
            reply = self.responder(data)
            if reply:
                self._inbox.append(reply)

    def drop_peer(self) -> None:
        with self._cv:
            self._connected = False
            self._inbox.clear()

    def close(self) -> None:
        self.drop_peer()
