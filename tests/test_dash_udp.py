"""The dashboard's MAVLink input over real loopback sockets (UDP and TCP), in process."""

from __future__ import annotations

import io
import socket
import threading
import time

import pytest
from rich.console import Console

from rctfc.dash.app import collect, run_dashboard
from rctfc.dash.demo import DemoVehicle, decode_packets
from rctfc.dash.model import TelemetryModel
from rctfc.dash.source import MavSource, parse_url
from rctfc.errors import InputError, LinkError

WAIT_S = 10.0  # upper bound for loopback delivery; tests finish as soon as the data is in


def poll_until(source: MavSource, model: TelemetryModel, done) -> None:  # noqa: ANN001
    end = time.monotonic() + WAIT_S
    while not done() and time.monotonic() < end:
        source.poll(model, 0.05)


def accept_while_polling(server: socket.socket, source: MavSource, model: TelemetryModel) -> socket.socket:
    server.setblocking(False)
    end = time.monotonic() + WAIT_S
    while time.monotonic() < end:
        try:
            conn, _ = server.accept()
            conn.setblocking(True)
            return conn
        except BlockingIOError:
            source.poll(model, 0.05)
    raise AssertionError("the dashboard did not reconnect")


@pytest.fixture
def udpin():
    source = MavSource("udpin:127.0.0.1:0")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    host, port = source.local_address().split(":")
    yield source, sock, (host, int(port))
    sock.close()
    source.close()


def test_loss_reorder_duplicates_over_udp(udpin):
    source, sock, addr = udpin
    v = DemoVehicle()
    hb = v.heartbeat()
    # sent numbers 0..39 in this order: 10 and 11 dropped, 20 and 21 swapped, 30 twice, 35 very late
    order = [s for s in range(40) if s not in (10, 11, 20, 21, 30, 35)]
    order = order[:order.index(22)] + [21, 20] + order[order.index(22):]
    order.insert(order.index(31), 30)
    order.insert(order.index(31), 30)
    order.append(35)
    for s in order:
        sock.sendto(v.pack(hb, seq=s), addr)
    model = TelemetryModel()
    poll_until(source, model, lambda: model.link.messages >= len(order))
    seq = model.streams[(1, 1)].seq
    assert (seq.received, seq.lost, seq.late, seq.duplicates) == (38, 2, 2, 1)
    assert model.link.datagrams == len(order)


def test_garbage_truncated_and_corrupted_datagrams_are_counted_and_survived(udpin):
    source, sock, addr = udpin
    v = DemoVehicle()
    good = [v.pack(m) for m in v.state(1.0)]
    corrupted = bytearray(v.pack(v.heartbeat()))
    corrupted[-3] ^= 0x55
    sock.sendto(b"\x00\x11garbage that is not MAVLink", addr)
    sock.sendto(good[0][:-5], addr)  # truncated: must not swallow the next datagram
    sock.sendto(good[1], addr)
    sock.sendto(bytes(corrupted), addr)
    sock.sendto(bytes(range(256)) * 4, addr)  # random-looking bytes with markers inside
    sock.sendto(b"".join(good[2:]), addr)
    model = TelemetryModel()
    poll_until(source, model, lambda: "ACTUATOR_CONTROL_TARGET" in model.counts)
    lk = model.link
    assert model.counts["LOCAL_POSITION_NED"] == 1  # the datagram after the truncated one
    assert model.counts["ATTITUDE_QUATERNION"] == 1
    assert "POSITION_TARGET_LOCAL_NED" not in model.counts
    assert lk.truncated >= 1 and lk.bad_crc >= 1 and lk.bad_prefix >= 2
    assert lk.bad_datagrams == 4 and lk.datagrams == 6
    assert model.tracking.pos is not None


def test_udpout_sends_only_gcs_heartbeats_and_receives_the_reply():
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(WAIT_S)
    port = peer.getsockname()[1]
    v = DemoVehicle()
    sent_by_dash: list = []

    def vehicle() -> None:
        data, dash_addr = peer.recvfrom(4096)  # learn the dashboard's address from its heartbeat
        sent_by_dash.extend(decode_packets(data))
        peer.settimeout(0.02)
        for k in range(100):
            peer.sendto(b"".join(v.pack(m) for m in [v.heartbeat(), *v.state(k / 100)]), dash_addr)
            try:
                while True:
                    sent_by_dash.extend(decode_packets(peer.recvfrom(4096)[0]))
            except TimeoutError:
                pass

    t = threading.Thread(target=vehicle)
    t.start()
    model = collect(f"udpout:127.0.0.1:{port}", seconds=2.5)
    t.join()
    peer.close()
    assert model.counts.get("LOCAL_POSITION_NED", 0) > 0 and model.vehicle.mode == "OFFBOARD"
    assert sent_by_dash, "the dashboard sent no heartbeat"
    kinds = {(m.get_type(), m.type, m.get_srcSystem(), m.get_srcComponent()) for m in sent_by_dash}
    assert kinds == {("HEARTBEAT", 6, 255, 190)}  # read-only: GCS heartbeats and nothing else


def test_no_heartbeat_means_nothing_is_sent(udpin):
    source, sock, addr = udpin
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    quiet = MavSource(f"udpout:127.0.0.1:{sock.getsockname()[1]}")
    model = TelemetryModel()
    from rctfc.dash.app import run_loop

    run_loop(quiet, model, duration_s=1.2, heartbeat=False)
    quiet.close()
    with pytest.raises(TimeoutError):
        sock.recvfrom(4096)


def test_tcp_link_survives_the_peer_going_away_and_coming_back():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(WAIT_S)
    port = server.getsockname()[1]
    v = DemoVehicle()
    source = MavSource(f"tcp:127.0.0.1:{port}")
    model = TelemetryModel()
    conn, _ = server.accept()
    # packets split at arbitrary byte boundaries across TCP segments
    wire = b"".join(v.pack(m) for k in range(20) for m in [v.heartbeat(), *v.state(k / 50)])
    for i in range(0, len(wire), 37):
        conn.sendall(wire[i:i + 37])
    poll_until(source, model, lambda: model.link.messages >= 100)
    assert model.link.messages == 100 and model.link.bad_prefix == 0
    conn.close()  # the vehicle goes away
    poll_until(source, model, lambda: model.link.link_errors >= 1)
    assert "closed" in model.link.last_error
    conn = accept_while_polling(server, source, model)  # the dashboard reconnects by itself
    conn.sendall(b"".join(v.pack(m) for m in v.state(1.0)))
    poll_until(source, model, lambda: model.link.messages >= 104)
    assert model.link.messages == 104
    assert model.streams[(1, 1)].seq.lost == 0
    conn.close()
    server.close()
    source.close()


def test_run_dashboard_stops_on_event_and_prints_plain_text():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stop = threading.Event()
    out = io.StringIO()
    opened: dict = {}
    ready = threading.Event()

    def on_open(source: MavSource, model: TelemetryModel) -> None:
        opened.update(addr=source.local_address(), model=model)
        ready.set()

    t = threading.Thread(target=run_dashboard, args=("udpin:127.0.0.1:0", stop),
                         kwargs={"console": Console(file=out, width=100), "on_open": on_open})
    t.start()
    assert ready.wait(WAIT_S)
    host, port = opened["addr"].split(":")
    v = DemoVehicle()
    for k in range(20):
        sock.sendto(b"".join(v.pack(m) for m in [v.heartbeat(), *v.state(k / 50)]), (host, int(port)))
    model = opened["model"]
    end = time.monotonic() + WAIT_S
    while model.counts.get("ACTUATOR_CONTROL_TARGET", 0) < 20 and time.monotonic() < end:
        time.sleep(0.02)
    stop.set()
    t.join(WAIT_S)
    sock.close()
    assert not t.is_alive()
    text = out.getvalue()
    assert "\x1b[" not in text  # not a terminal: plain text
    assert "mode OFFBOARD" in text and "ARMED" in text
    assert model.counts["LOCAL_POSITION_NED"] == 20
    assert "LOCAL_POSITION_NED" in text and "ACTUATOR_CONTROL_TARGET" in text


def test_bad_urls_are_rejected_with_a_clear_message():
    with pytest.raises(InputError, match="not a MAVLink connection string"):
        parse_url("http://example.com")
    with pytest.raises(InputError, match="PORT 0..65535"):
        parse_url("udpin:127.0.0.1:70000")
    with pytest.raises(InputError, match="needs a real PORT"):
        parse_url("udpout:127.0.0.1:0")
    assert parse_url("127.0.0.1:14550") == ("udpin:127.0.0.1:14550", None)
    assert parse_url("/dev/ttyUSB0,921600") == ("/dev/ttyUSB0", 921600)
    with pytest.raises(InputError, match="no such pymavlink"):
        MavSource("udpin:127.0.0.1:0", dialect="nonexistent")


def test_tcp_to_a_closed_port_is_a_link_error():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(LinkError, match="cannot open"):
        MavSource(f"tcp:127.0.0.1:{port}")


def test_background_dashboard_for_rctfc_fly():
    from rctfc.dash.cli import start_background_dashboard

    out = io.StringIO()
    stop, url = start_background_dashboard(console=Console(file=out, width=100))
    assert url.startswith("udpout:127.0.0.1:")
    port = int(url.rpartition(":")[2])
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    v = DemoVehicle()
    for k in range(10):
        sock.sendto(b"".join(v.pack(m) for m in [v.heartbeat(), *v.state(k / 50)]), ("127.0.0.1", port))
    end = time.monotonic() + WAIT_S
    while stop.model.counts.get("ACTUATOR_CONTROL_TARGET", 0) < 10 and time.monotonic() < end:
        time.sleep(0.02)
    stop.set()  # returns after the dashboard's last frame
    sock.close()
    assert not stop.thread.is_alive()
    assert f"rctfc dash udpin:127.0.0.1:{port}" in out.getvalue()
    assert "mode OFFBOARD" in out.getvalue() and stop.model.counts["LOCAL_POSITION_NED"] == 10
