"""What a block's sequence number and stamp say about the stream: next, lost, late, restarted.

A publisher numbers its blocks ``seq = 0, 1, 2 ...`` and stamps each with the
time of its last sample. Between two blocks of one stream the stamps advance
by one block's duration per sequence step; anything else is a different
stream: a bag played again (``--loop``: the same numbers and stamps once
more), a publisher restarted (numbers from 0, stamps newer or older), a clock
reset under ``use_sim_time``, or a crafted block (a sequence jump of 10^12).
:class:`SequenceTracker` tells these apart, so that a window buffer drops
only what is really late or doubled and starts over on anything else:
no input can make it permanently deaf.
"""

from __future__ import annotations

import enum
from collections import OrderedDict
from dataclasses import dataclass

from bearing_monitor.core.config import param, validate

__all__ = ['Arrival', 'ArrivalKind', 'SequenceConfig', 'SequenceTracker']


@dataclass(frozen=True)
class SequenceConfig:
    """How far a stream may stray before it counts as a new one.

    Parameters
    ----------
    reorder_blocks : int
        A block not seen before, up to this many sequence steps behind the
        newest one and with a stamp that fits its place, is late (dropped,
        counted); further back it starts a new stream. A block seen before
        is a duplicate when it repeats one of the last two, otherwise the
        stream started again.
    max_gap_s : float
        A gap (lost blocks) longer than this, s, is not a gap but a new stream.
    stamp_tolerance : float
        Fraction of a block's duration by which stamps may stray from the
        sequence numbers (publisher jitter) and still fit them.
    """

    reorder_blocks: int = param(64, lo=1, hi=100_000)
    max_gap_s: float = param(3600.0, lo=0.0, lo_open=True, hi=1.0e6)
    stamp_tolerance: float = param(0.5, lo=0.0, hi=10.0)

    def __post_init__(self) -> None:
        validate(self)


class ArrivalKind(enum.Enum):
    """What one block is to the stream."""

    FIRST = 'first'
    NEXT = 'next'
    LOST = 'lost'
    DUPLICATE = 'duplicate'
    LATE = 'late'
    RESTART = 'restart'


@dataclass(frozen=True)
class Arrival:
    """The verdict on one block: its kind, lost blocks before it, and why a restart."""

    kind: ArrivalKind
    lost: int = 0
    reason: str = ''

    @property
    def accepted(self) -> bool:
        """True when the block's samples belong in the buffer."""
        return self.kind not in (ArrivalKind.DUPLICATE, ArrivalKind.LATE)


class SequenceTracker:
    """Judge each block's (seq, stamp) against the stream seen so far.

    Parameters
    ----------
    config : SequenceConfig
        Reordering window, longest gap, stamp tolerance.
    """

    def __init__(self, config: SequenceConfig = SequenceConfig()) -> None:
        self.config = config
        self._last: tuple[int, int] | None = None
        self._block_ns = 0.0
        self._recent: OrderedDict[int, int] = OrderedDict()

    def forget(self) -> None:
        """Start from nothing (the next block is FIRST)."""
        self._last = None
        self._recent.clear()

    def _fits(self, steps: int, dt_ns: int) -> bool:
        """True when ``dt_ns`` is what ``steps`` sequence steps take, within the tolerance."""
        want = steps * self._block_ns
        return abs(dt_ns - want) <= self.config.stamp_tolerance * self._block_ns * max(
            1, abs(steps)) + 1.0

    def _ahead(self, seq: int, stamp: int, last_seq: int, last_stamp: int) -> Arrival:
        steps = seq - last_seq
        dt = stamp - last_stamp
        if dt <= 0:
            return Arrival(ArrivalKind.RESTART, reason=f'time went back by {-dt / 1e9:.3g} s '
                                                       f'(seq {last_seq} -> {seq})')
        if steps == 1 and dt <= self.config.max_gap_s * 1e9:
            return Arrival(ArrivalKind.NEXT)
        if dt > self.config.max_gap_s * 1e9 or not self._fits(steps, dt):
            return Arrival(ArrivalKind.RESTART,
                           reason=f'seq jumped {last_seq} -> {seq} while the stamp moved '
                                  f'{dt / 1e9:.3g} s')
        return Arrival(ArrivalKind.LOST, lost=steps - 1)

    def _behind(self, seq: int, stamp: int, last_seq: int, last_stamp: int) -> Arrival:
        back = last_seq - seq
        seen = self._recent.get(seq)
        if seen is not None:
            # The same block again: a re-send of the last one or two is a duplicate;
            # further back it is the stream played again (a bag's --loop).
            if seen == stamp and back <= 1:
                return Arrival(ArrivalKind.DUPLICATE)
            return Arrival(ArrivalKind.RESTART, reason=f'seq went back {last_seq} -> {seq} '
                                                       '(the stream started again)')
        if back < self.config.reorder_blocks and stamp < last_stamp \
                and self._fits(back, last_stamp - stamp):
            return Arrival(ArrivalKind.LATE)
        return Arrival(ArrivalKind.RESTART, reason=f'seq went back {last_seq} -> {seq}')

    def judge(self, seq: int, stamp_ns: int, duration_ns: float) -> Arrival:
        """The verdict on a block ``seq`` stamped ``stamp_ns`` lasting ``duration_ns``.

        An accepted block (first, next, after a gap, or starting a new
        stream) becomes the reference for the next one.
        """
        if self._last is None:
            verdict = Arrival(ArrivalKind.FIRST)
        else:
            last_seq, last_stamp = self._last
            if seq > last_seq:
                verdict = self._ahead(seq, stamp_ns, last_seq, last_stamp)
            else:
                verdict = self._behind(seq, stamp_ns, last_seq, last_stamp)
        if verdict.kind == ArrivalKind.RESTART:
            self._recent.clear()
        if verdict.accepted:
            self._last = (seq, stamp_ns)
            self._block_ns = float(duration_ns)
            self._recent[seq] = stamp_ns
            while len(self._recent) > self.config.reorder_blocks:
                self._recent.popitem(last=False)
        return verdict
