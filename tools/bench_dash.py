"""Dashboard speed: model update, parse + update, render, and UDP throughput (python tools/bench_dash.py)."""

from __future__ import annotations

import io
import socket
import threading
import time

from rich.console import Console

from rctfc.dash.demo import DemoVehicle, decode_packets
from rctfc.dash.model import TelemetryModel
from rctfc.dash.source import MavSource
from rctfc.dash.view import render


def per_call_us(fn, n: int) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    for k in range(n):
        fn(k)
    return (time.perf_counter() - t0) / n * 1e6


def send(datagrams: list[bytes], addr: tuple[str, int], rate: int, sent: list[int]) -> None:
    """Send 3 s of datagrams paced at `rate` per second."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.monotonic()
    for k in range(3 * rate):
        s.sendto(datagrams[k % len(datagrams)], addr)
        sent[0] += 1
        delay = t0 + (k + 1) / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    s.close()


def main() -> None:
    v = DemoVehicle()
    n = 2000
    datagrams = [b"".join(v.pack(m) for m in v.state(k / 1000)) for k in range(n)]
    msgs = [decode_packets(d) for d in datagrams]
    model = TelemetryModel()
    us = per_call_us(lambda k: [model.handle(m, 1.0 + k / 1000) for m in msgs[k]], n) / 4
    print(f"model.handle: {us:.2f} us per message")
    src = MavSource("udpin:127.0.0.1:0")
    model = TelemetryModel()
    us = per_call_us(lambda k: src.feed(datagrams[k], model, 1.0 + k / 1000), n) / 4
    print(f"parse + handle: {us:.2f} us per message")
    console = Console(file=io.StringIO(), width=120, force_terminal=True)
    ms = per_call_us(lambda k: console.print(render(model)), 50) / 1000
    print(f"render (120 columns, terminal): {ms:.1f} ms per frame")

    # UDP: a sender thread paced at `rate` datagrams/s (4 messages each) for 3 s, while a redraw runs at 5 Hz
    host, port = src.local_address().split(":")
    for rate in (1000, 2000, 4000):
        model = TelemetryModel()
        sent = [0]
        th = threading.Thread(target=send, args=(datagrams, (host, int(port)), rate, sent))
        th.start()
        next_draw = time.monotonic()
        while th.is_alive() or src.poll(model, 0.2):
            if time.monotonic() >= next_draw:
                console.print(render(model))
                next_draw += 0.2
            src.poll(model, 0.02)
        print(f"UDP {rate} datagrams/s ({4 * rate} msg/s), 5 Hz redraw: received "
              f"{model.link.datagrams}/{sent[0]} datagrams")
    src.close()


if __name__ == "__main__":
    main()
