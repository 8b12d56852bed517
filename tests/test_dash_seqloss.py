"""Packet loss counting from MAVLink sequence numbers (rctfc.dash.seqloss), also through real packets."""

from __future__ import annotations

from rctfc.dash.demo import DemoVehicle, decode_packets
from rctfc.dash.model import TelemetryModel
from rctfc.dash.seqloss import SeqTracker


def feed(seqs: list[int]) -> SeqTracker:
    t = SeqTracker()
    for s in seqs:
        t.update(s)
    return t


def counts(t: SeqTracker) -> tuple[int, int, int, int, int]:
    return t.received, t.lost, t.late, t.duplicates, t.restarts


def test_in_order_stream_through_wraparound_has_no_loss():
    seqs = [(200 + k) % 256 for k in range(600)]  # wraps at 256 twice
    assert counts(feed(seqs)) == (600, 0, 0, 0, 0)


def test_dropped_packets_are_counted_across_the_wrap():
    seqs = [(250 + k) % 256 for k in range(20)]
    dropped = {(250 + k) % 256 for k in (3, 6, 7, 8)}  # 253, 0, 1, 2
    t = feed([s for s in seqs if s not in dropped])
    assert counts(t) == (16, 4, 0, 0, 0)
    assert abs(t.loss_ratio() - 4 / 20) < 1e-12


def test_late_packet_is_not_loss_and_not_counted_twice():
    t = feed([10, 11, 13, 14, 12, 15])  # 12 arrives late
    assert counts(t) == (6, 0, 1, 0, 0)
    t.update(12)  # the same packet again: now a duplicate
    assert counts(t) == (6, 0, 1, 1, 0)


def test_late_packet_across_the_wrap():
    t = feed([254, 255, 1, 2, 0, 3])
    assert counts(t) == (6, 0, 1, 0, 0)


def test_duplicates_are_neither_received_nor_lost():
    t = feed([5, 6, 6, 7, 5, 8, 8, 8])
    assert counts(t) == (4, 0, 0, 4, 0)


def test_mixture_of_drop_reorder_duplicate():
    # sent 0..9; 3 dropped, 5 and 6 swapped, 8 duplicated, 7 arrives twice (once late)
    t = feed([0, 1, 2, 4, 6, 5, 7, 8, 8, 9, 7])
    assert counts(t) == (9, 1, 1, 2, 0)


def test_packet_from_before_the_first_one_seen_is_late():
    t = feed([100, 101, 99, 102])
    assert counts(t) == (4, 0, 1, 0, 0)


def test_sender_restart_resynchronises_instead_of_counting_duplicates_forever():
    t = feed(list(range(0, 60)) + list(range(0, 30)))  # the sender restarted its counter at 0
    received, lost, late, dups, restarts = counts(t)
    assert restarts == 1
    assert dups == 0
    assert received == 90
    assert lost == 0


def test_large_jump_is_counted_as_loss_up_to_half_the_window():
    t = feed([0, 100])
    assert counts(t) == (2, 99, 0, 0, 0)


def test_model_counts_loss_per_sender_from_real_packets():
    """Packets built by pymavlink with explicit sequence numbers, parsed back, fed to the model."""
    a, b = DemoVehicle(sysid=1, compid=1), DemoVehicle(sysid=1, compid=191)
    hb = DemoVehicle.heartbeat()
    wire = b""
    for s in [250, 251, 253, 254, 252, 255, 0, 0, 3]:  # 252 late, 0 duplicated, 1 and 2 lost
        wire += a.pack(hb, seq=s)
    for s in [7, 8, 9]:
        wire += b.pack(hb, seq=s)
    model = TelemetryModel()
    for msg in decode_packets(wire):
        model.handle(msg, 1.0)
    sa, sb = model.streams[(1, 1)].seq, model.streams[(1, 191)].seq
    assert counts(sa) == (8, 2, 1, 1, 0)
    assert counts(sb) == (3, 0, 0, 0, 0)
    assert model.total_loss() == (2, 11)


def test_sender_that_never_increments_is_flagged_frozen():
    t = feed([0] * 40)
    assert t.frozen and t.received == 1 and t.lost == 0
    t.update(1)
    assert not t.frozen
    assert not feed([3, 3, 4, 4, 5, 5]).frozen  # duplicated link, counting sender
