"""A TCP server for one client at a time: PX4's side of the link (PX4 connects, the simulator
listens)."""
from __future__ import annotations

import errno
import select
import socket
import struct

from .base import PeerGone


#: below this a receive timeout is polled (SO_RCVTIMEO counts in the kernel's timer ticks)
_MIN_TIMED_S = 0.02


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
        self._timed = 0.0               # the peer socket's SO_RCVTIMEO (0: non-blocking)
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
        self._timed = 0.0
        return True

    def recv(self, timeout: float) -> bytes:
        """What the peer sent within `timeout` s (b"" when nothing came). The lockstep waits
        with one timeout again and again: that one is the socket's own receive timeout
        (SO_RCVTIMEO on a blocking socket), so each wait is one recv syscall, not a poll and
        a recv; a zero timeout is one non-blocking recv."""
        sock = self._require_peer()
        try:
            if timeout <= 0:
                data = sock.recv(65536, socket.MSG_DONTWAIT)
            elif timeout == self._timed:
                data = sock.recv(65536)
            elif timeout >= _MIN_TIMED_S:
                self._time_recv(sock, timeout)
                data = sock.recv(65536)
            else:                           # shorter than the kernel's timer tick: poll
                if not self._poll.poll(timeout * 1000.0):
                    return b""
                data = sock.recv(65536, socket.MSG_DONTWAIT)
        except BlockingIOError:             # nothing within the timeout
            return b""
        except OSError as e:
            raise self._gone(e) from e
        if not data:
            raise self._gone(None)
        return data

    def _time_recv(self, sock: socket.socket, timeout: float) -> None:
        """Make `sock` blocking with a receive timeout of `timeout` s (send stays as it was:
        it retries on a full buffer either way)."""
        if self._timed == 0.0:
            sock.setblocking(True)
        whole = int(timeout)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                        struct.pack("@ll", whole, int((timeout - whole) * 1e6)))
        self._timed = timeout

    def send(self, data: bytes) -> None:
        sock = self._require_peer()
        try:                                # the common case: all of it at once
            n = sock.send(data, socket.MSG_DONTWAIT)
        except BlockingIOError:
            n = 0
        except OSError as e:
            raise self._gone(e) from e
        if n != len(data):
            self._send_rest(sock, memoryview(data)[n:])

    def _send_rest(self, sock: socket.socket, view: memoryview) -> None:
        while view:
            try:
                n = sock.send(view, socket.MSG_DONTWAIT)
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
