"""A UDP endpoint: datagrams in with their sender, datagrams out to an address. No parsing.

ArduPilot's JSON backend sends its servo frames to the physics program's port (9002) from an
unbound socket, and reads the answer on that same socket: so the physics side listens, and
replies to whatever address each frame came from. A new ArduPilot process usually comes from a
new source port. `push_back()` returns a datagram to the front of the queue, so the frame that
revealed a new process opens the next session.
"""
from __future__ import annotations

import collections
import errno
import socket
import struct

Address = tuple[str, int]


class UdpEndpoint:
    """Bound to `host:port` (`port=0`: a free port, see `.port`); loopback by default."""

    def __init__(self, host: str = "127.0.0.1", port: int = 9002) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as e:
            self._sock.close()
            raise OSError(e.errno, f"bridge: cannot listen on UDP {host}:{port} ({e.strerror}). "
                          "Is another simulator running? Pick another port (--port).") from e
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        # One system call a datagram each way: a blocking socket whose reads time out in the
        # kernel (SO_RCVTIMEO), MSG_DONTWAIT where nothing may wait.
        self._sock.setblocking(True)
        self._timeout = -1.0
        self.host, self.port = self._sock.getsockname()[:2]
        self.address = f"{self.host}:{self.port}"
        self._back: collections.deque[tuple[bytes, Address]] = collections.deque()
        self.send_errors = 0

    def recv_from(self, timeout: float) -> tuple[bytes, Address] | None:
        """The next datagram and its sender within `timeout` s, else None."""
        if self._back:
            return self._back.popleft()
        try:
            if timeout <= 0:
                return self._sock.recvfrom(65536, socket.MSG_DONTWAIT)
            if timeout != self._timeout:
                self._set_timeout(timeout)
            return self._sock.recvfrom(65536)
        except (BlockingIOError, InterruptedError, ConnectionRefusedError):
            return None     # ConnectionRefused: an ICMP error from an earlier send, not data

    def _set_timeout(self, timeout: float) -> None:
        sec = int(timeout)
        usec = max(1, int((timeout - sec) * 1e6)) if sec == 0 else int((timeout - sec) * 1e6)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                              struct.pack("ll", sec, usec))
        self._timeout = timeout

    def push_back(self, data: bytes, addr: Address) -> None:
        self._back.appendleft((data, addr))

    def send_to(self, data: bytes, addr: Address) -> None:
        """Send one datagram; a peer that has gone (ICMP unreachable) is not an error here:
        UDP has no connection, and the link decides when a peer has gone."""
        try:
            self._sock.sendto(data, socket.MSG_DONTWAIT, addr)
        except (BlockingIOError, ConnectionRefusedError):
            self.send_errors += 1
        except OSError as e:
            if e.errno not in (errno.ENOBUFS, errno.EAGAIN, errno.ECONNREFUSED):
                raise
            self.send_errors += 1

    def close(self) -> None:
        self._back.clear()
        self._sock.close()
