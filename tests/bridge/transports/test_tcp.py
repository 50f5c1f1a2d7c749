"""The TCP server's waits: the lockstep's repeated timeout is one recv on a socket with that
receive timeout (no poll beside it), a zero timeout never blocks, a short one is polled, a
partial send is finished, and a peer that hangs up is PeerGone."""
from __future__ import annotations

import socket
import threading
import time

import pytest

from bridge.transports.base import PeerGone
from bridge.transports.tcp import TcpServer


@pytest.fixture
def pair():
    server = TcpServer(port=0)
    client = socket.create_connection(("127.0.0.1", server.port))
    assert server.wait_peer(5.0)
    yield server, client
    client.close()
    server.close()


def test_each_kind_of_wait_returns_what_came_or_nothing(pair):
    server, client = pair
    t = time.monotonic()
    assert server.recv(0.0) == b""
    assert server.recv(0.001) == b""           # polled: shorter than the timer's tick
    assert server.recv(0.05) == b""            # the socket's own receive timeout
    assert time.monotonic() - t >= 0.05
    client.sendall(b"abc")
    assert server.recv(0.05) == b"abc"
    threading.Timer(0.02, lambda: client.sendall(b"late")).start()
    assert server.recv(2.0) == b"late"        # woken by the data, not the timeout
    client.sendall(b"now")
    time.sleep(0.05)
    assert server.recv(0.0) == b"now"


def test_a_long_send_arrives_whole(pair):
    server, client = pair
    data = bytes(range(256)) * 40000           # far more than the socket buffers hold
    got = bytearray()

    def read():
        while len(got) < len(data):
            got.extend(client.recv(1 << 20))

    reader = threading.Thread(target=read)
    reader.start()
    server.send(data)
    reader.join(30)
    assert bytes(got) == data


def test_a_peer_that_hangs_up_is_gone_whatever_the_wait(pair):
    server, client = pair
    client.close()
    time.sleep(0.05)
    with pytest.raises(PeerGone, match="closed the connection"):
        server.recv(0.05)
    server.drop_peer()
    with pytest.raises(PeerGone, match="no peer"):
        server.recv(0.0)
