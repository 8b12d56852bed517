"""The link layer on its own: packing, sequence numbers, the native CRC, URLs, bad input."""

from __future__ import annotations

import socket

import pytest
from pymavlink.dialects.v20 import common

from rctfc.errors import InputError
from rctfc.link import open_link


def test_pymavlink_uses_the_native_crc():
    # fastcrc is installed and used: ~9 us less per message (docs/DESIGN.md#m3-pymavlink)
    assert common.mcrf4xx is not None


def test_udp_pair_round_trip_packs_both_messages_in_one_datagram():
    server = open_link("udpin:127.0.0.1:0", 1, 1)
    client = open_link(server.local_url, 1, 191)
    try:
        assert server.send(server.mav.heartbeat_encode(2, 12, 0, 0, 3)) is False  # udpin: no peer yet
        client.send(client.mav.heartbeat_encode(18, 8, 0, 0, 4))
        assert [m.get_type() for m in server.recv(2.0)] == ["HEARTBEAT"]
        server.send(server.mav.attitude_quaternion_encode(7, 1, 0, 0, 0, 0, 0, 0),
                    server.mav.local_position_ned_encode(7, 1, 2, 3, 0, 0, 0))
        msgs = client.recv(2.0)
        assert [m.get_type() for m in msgs] == ["ATTITUDE_QUATERNION", "LOCAL_POSITION_NED"]
        assert [m.get_seq() for m in msgs] == [0, 1] and server.counters.datagrams_out == 1
        assert client.recv(0.0) == []  # nothing more queued: polling returns at once
    finally:
        server.close()
        client.close()


def test_garbage_is_counted_and_the_next_datagram_still_parses():
    server = open_link("udpin:127.0.0.1:0", 1, 1)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        port = server.sock.getsockname()[1]
        raw.sendto(b"\xfd\x09garbage-not-mavlink", ("127.0.0.1", port))
        tx = common.MAVLink(None, srcSystem=9, srcComponent=1)
        raw.sendto(tx.heartbeat_encode(2, 12, 0, 0, 3).pack(tx), ("127.0.0.1", port))
        got = []
        for _ in range(4):
            got += server.recv(1.0)
            if got:
                break
        assert [m.get_type() for m in got] == ["HEARTBEAT"] and got[0].get_srcSystem() == 9
        assert server.counters.bad_crc >= 1
    finally:
        raw.close()
        server.close()


@pytest.mark.parametrize("url", ["udpin:127.0.0.1", "udpout:localhost:port"])
def test_malformed_udp_url_is_a_clear_error(url):
    with pytest.raises(InputError, match="HOST:PORT"):
        open_link(url)
