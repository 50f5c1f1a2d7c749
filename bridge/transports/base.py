"""What every transport is: bytes only, no parsing, no protocol, no timing policy.

A transport serves one peer at a time and outlives it: `wait_peer()` accepts the next one,
`drop_peer()` lets it go (the listening side stays up for the next autopilot process).
`recv(timeout)` returns the bytes available within `timeout` s (b"" when none came) and raises
`PeerGone` when the peer has closed; `send()` raises `PeerGone` likewise. A datagram transport
(`udp.UdpEndpoint`) has no peer to accept: its link tells processes apart by address.
"""
from __future__ import annotations

from typing import Protocol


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
