"""Byte transports: where frames travel. No parsing, no protocol, no timing policy here.

A transport serves one peer at a time and outlives it: `wait_peer()` accepts the next one,
`drop_peer()` lets it go (the listening side stays up for the next autopilot process).
`recv(timeout)` returns the bytes available within `timeout` s (b"" when none came) and raises
`PeerGone` when the peer has closed; `send()` raises `PeerGone` likewise.
"""
from __future__ import annotations

import collections
import errno
import select
import socket
import threading
from typing import Callable, Protocol


class PeerGone(ConnectionError):
    """The peer closed or reset the connection."""


class Transport(Protocol):
    address: str

    @property
    def connected(self) -> bool: ...

    def wait_peer(self, timeout: float) -> bool: ...

    def recv(self, timeout: float) -> bytes: ...

    def send(self, data: bytes) -> None: ...

    def drop_peer(self) -> None: ...

    def close(self) -> None: ...


class TcpServer:
    """A TCP server for one client at a time (PX4 is the client; the simulator listens).

    `port=0` picks a free port (see `.port`). Loopback by default: a simulator port open to the
    network lets anyone fly your physics.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 4560) -> None:
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._listener.bind((host, port))
        except OSError as e:
            self._listener.close()
            raise OSError(e.errno, f"bridge: cannot listen on {host}:{port} ({e.strerror}). "
                          "Is another simulator running? Pick another port (--port).") from e
        self._listener.listen(1)
        self.host, self.port = self._listener.getsockname()[:2]
        self.address = f"{self.host}:{self.port}"
        self._peer: socket.socket | None = None
        self._poll = select.poll()
        self.peer_address = ""

    @property
    def connected(self) -> bool:
        return self._peer is not None

    def wait_peer(self, timeout: float) -> bool:
        """Accept the next client within `timeout` s; True when one is connected."""
        if self._peer is not None:
            return True
        ready, _, _ = select.select([self._listener], [], [], max(0.0, timeout))
        if not ready:
            return False
        sock, addr = self._listener.accept()
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        self._peer, self.peer_address = sock, f"{addr[0]}:{addr[1]}"
        self._poll = select.poll()
        self._poll.register(sock, select.POLLIN | select.POLLPRI)
        return True

    def recv(self, timeout: float) -> bytes:
        sock = self._require_peer()
        if timeout > 0 and not self._poll.poll(timeout * 1000.0):
            return b""                      # poll, then one recv: two syscalls a lockstep wait
        try:
            data = sock.recv(65536)
        except BlockingIOError:
            return b""
        except OSError as e:
            raise self._gone(e) from e
        if not data:
            raise self._gone(None)
        return data

    def send(self, data: bytes) -> None:
        sock = self._require_peer()
        view = memoryview(data)
        while view:
            try:
                n = sock.send(view)
            except BlockingIOError:
                select.select([], [sock], [], 1.0)
                continue
            except OSError as e:
                raise self._gone(e) from e
            view = view[n:]

    def _require_peer(self) -> socket.socket:
        if self._peer is None:
            raise PeerGone(f"bridge: no peer on {self.address}")
        return self._peer

    def _gone(self, err: OSError | None) -> PeerGone:
        why = ("closed the connection" if err is None or err.errno is None
               else errno.errorcode.get(err.errno, str(err)))
        return PeerGone(f"peer {self.peer_address} on {self.address} {why}")

    def drop_peer(self) -> None:
        if self._peer is not None:
            self._peer.close()
            self._peer = None

    def close(self) -> None:
        self.drop_peer()
        self._listener.close()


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
