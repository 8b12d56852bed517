"""Packet loss from MAVLink sequence numbers, per sender (system id, component id).

Every MAVLink sender numbers its packets with an 8-bit counter (one counter for all its messages).
`SeqTracker.update(seq)` classifies each received number against the newest one seen (`last`), using
the distance d = (seq - last) mod 256:

- d == 0: a duplicate of the newest packet.
- 1 <= d <= 128: the stream moved ahead; the d - 1 numbers skipped are marked MISSING and counted lost.
- 129 <= d <= 255: the packet is b = 256 - d (1..127) numbers behind the newest one. The tracker
  remembers the last 128 numbers as RECEIVED / MISSING:
  - MISSING: a late (reordered) packet: it is taken off the lost count (never counted twice);
  - RECEIVED: a duplicate (not counted as received, not as loss);
  - not known: a packet sent just before the first one we saw: counted received and late.
- A sender that never increments its number (every packet a duplicate of the last, 16 in a row) is
  flagged `frozen`: its loss cannot be measured.
- Sender restart: FOUR duplicates in a row whose numbers follow each other (n, n+1, n+2, n+3) mean the
  sender started counting again; the tracker resynchronises there (counted in `restarts`, those four
  packets count as received).

Limits (inherent in an 8-bit counter): a gap of more than 128 packets aliases (it may be counted as
fewer losses, or as late/duplicate packets); a packet reordered by more than 127 places looks like a
jump ahead. A corrupted packet (bad CRC) is reported separately by the parser and also shows up here
as a gap: it was lost.

loss ratio = lost / (received + lost), duplicates excluded.
"""

from __future__ import annotations

UNKNOWN, RECEIVED, MISSING = 0, 1, 2
AHEAD_MAX = 128  # d in 1..128 is a forward jump, d in 129..255 is behind the newest packet
RESTART_RUN = 4  # consecutive in-order duplicates that mean "the sender restarted its counter"
FROZEN_RUN = 16  # packets in a row with one number: the sender does not count


class SeqTracker:
    """Loss, reordering and duplicate counts for one sender. Plain ints, O(1) per in-order packet."""

    __slots__ = ("last", "received", "lost", "late", "duplicates", "restarts", "_state", "_dup_run",
                 "_dup_prev", "_same_run")

    def __init__(self) -> None:
        self.last = -1  # newest sequence number seen, -1 before the first packet
        self.received = 0  # distinct packets received (duplicates excluded)
        self.lost = 0  # numbers skipped and not (yet) received late
        self.late = 0  # packets that arrived after a newer one (reordered)
        self.duplicates = 0
        self.restarts = 0
        self._state = bytearray(256)  # RECEIVED / MISSING for the 128 numbers up to `last`
        self._dup_run = 0
        self._dup_prev = -1
        self._same_run = 0  # packets in a row with the same number as the newest one

    @property
    def frozen(self) -> bool:
        """The sender does not increment its sequence number (loss cannot be measured)."""
        return self._same_run >= FROZEN_RUN

    def loss_ratio(self) -> float:
        total = self.received + self.lost
        return self.lost / total if total else 0.0

    def update(self, seq: int) -> str:
        """Account for one received sequence number (0..255). Returns 'new', 'late' or 'duplicate'."""
        seq &= 0xFF
        st = self._state
        if self.last < 0:
            self.last = seq
            st[seq] = RECEIVED
            self.received += 1
            return "new"
        d = (seq - self.last) & 0xFF
        self._same_run = self._same_run + 1 if d == 0 else 0
        if 0 < d <= AHEAD_MAX:
            last = self.last
            for k in range(1, d):  # skipped numbers
                p = (last + k) & 0xFF
                st[(p + 128) & 0xFF] = UNKNOWN  # leaves the 128-number window
                st[p] = MISSING
            st[(seq + 128) & 0xFF] = UNKNOWN
            st[seq] = RECEIVED
            self.last = seq
            self.lost += d - 1
            self.received += 1
            self._dup_run = 0
            return "new"
        if d != 0 and st[seq] != RECEIVED:
            if st[seq] == MISSING:
                self.lost -= 1
            st[seq] = RECEIVED
            self.received += 1
            self.late += 1
            self._dup_run = 0
            return "late"
        return self._duplicate(seq)

    def _duplicate(self, seq: int) -> str:
        self.duplicates += 1
        self._dup_run = self._dup_run + 1 if self._dup_run and seq == ((self._dup_prev + 1) & 0xFF) else 1
        self._dup_prev = seq
        if self._dup_run >= RESTART_RUN:  # the sender restarted: resynchronise on this run
            self.restarts += 1
            self.duplicates -= RESTART_RUN
            self.received += RESTART_RUN
            self._state = bytearray(256)
            for k in range(RESTART_RUN):
                self._state[(seq - k) & 0xFF] = RECEIVED
            self.last = seq
            self._dup_run = 0
        return "duplicate"
