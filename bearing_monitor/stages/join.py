"""Join the four per-window topics of the envelope node on their ``window_seq``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bearing_monitor.core.diagnosis.analysis import WindowAnalysis
from bearing_monitor.errors import InputError
from bearing_monitor.wire.arrays import BandBlock, SpectrumBlock
from bearing_monitor.wire.payloads import analysis_from_parts

__all__ = ['MAX_PENDING', 'PARTS', 'JoinedWindow', 'WindowJoin']

#: The parts of one window: ``bearing/spectrum``, ``bearing/envelope_spectrum``,
#: ``bearing/band`` and ``bearing/window_status``.
PARTS = ('spectrum', 'envelope', 'band', 'status')
#: Windows kept waiting for their missing parts before they count as incomplete.
MAX_PENDING = 8


@dataclass(frozen=True)
class JoinedWindow:
    """A window whose four parts arrived: its analysis, rebuilt, and its status object."""

    window_seq: int
    stamp_ns: int
    analysis: WindowAnalysis
    status: dict[str, Any]


class WindowJoin:
    """Collect the parts of each window; hand over a window once all four are in.

    Parts of several windows may interleave (the four topics are separate
    streams); a window still missing parts when :data:`MAX_PENDING` newer
    ones are waiting is dropped and counted as incomplete.
    """

    def __init__(self, max_pending: int = MAX_PENDING) -> None:
        self.max_pending = max_pending
        self.incomplete = 0
        self.last_incomplete_at = -math.inf
        self._pending: dict[int, dict[str, Any]] = {}

    @staticmethod
    def _seq(part: str, value: Any) -> int:
        if part == 'status':
            seq = value.get('window_seq')
            if isinstance(seq, bool) or not isinstance(seq, int) or seq < 0:
                err = f'window_status: window_seq must be an integer >= 0 (got {seq!r})'
                raise InputError(err)
            return seq
        if not isinstance(value, (SpectrumBlock, BandBlock)):
            err = f'unknown window part {part!r}'
            raise InputError(err)
        return value.window_seq

    def add(self, part: str, value: Any, now: float) -> JoinedWindow | None:
        """Add one decoded part at time ``now`` (s); the window it completes, if any.

        Raises
        ------
        InputError
            The parts of the completed window disagree (channels, fields).
        """
        if part not in PARTS:
            err = f'unknown window part {part!r} (parts: {PARTS})'
            raise InputError(err)
        seq = self._seq(part, value)
        entry = self._pending.setdefault(seq, {})
        entry[part] = value
        joined = None
        if len(entry) == len(PARTS):
            del self._pending[seq]
            status = entry['status']
            analysis = analysis_from_parts(status, entry['spectrum'], entry['envelope'],
                                           entry['band'])
            stamp = status.get('stamp_ns', 0)
            if isinstance(stamp, bool) or not isinstance(stamp, int) or stamp < 0:
                err = f'window_status: stamp_ns must be an integer >= 0 (got {stamp!r})'
                raise InputError(err)
            joined = JoinedWindow(seq, stamp, analysis, status)
        while len(self._pending) > self.max_pending:
            self._pending.pop(min(self._pending))
            self.incomplete += 1
            self.last_incomplete_at = now
        return joined
