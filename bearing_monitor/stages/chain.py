"""The node chain offline: blocks through the envelope and diagnosis stages.

:func:`run_stream` runs exactly the stages the envelope and diagnosis nodes
run (the float32 rounding of what the topics carry included), so a bag
analysed with ``bearing-monitor analyze BAG`` gives the decisions a replay
through the nodes gives.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from bearing_monitor.core.diagnosis.analysis import AnalysisConfig
from bearing_monitor.core.diagnosis.diagnose import Diagnosis, DiagnosisConfig
from bearing_monitor.core.stream.blocks import AccelBlock, RigInfo
from bearing_monitor.core.stream.hysteresis import BearingDecision, TrackerConfig
from bearing_monitor.core.stream.windows import StreamConfig, StreamCounters
from bearing_monitor.stages.diagnosis import DiagnosisStage
from bearing_monitor.stages.envelope import EnvelopeStage

__all__ = ['StreamResult', 'run_stream']


@dataclass(frozen=True)
class StreamResult:
    """What :func:`run_stream` returns.

    Attributes
    ----------
    decisions : dict
        ``{bearing: (BearingDecision per window, ...)}``.
    counters : StreamCounters
        Blocks, windows, lost and out-of-order blocks.
    last_diagnosis : dict
        ``{bearing: Diagnosis}`` of the last window (its evidence and channels).
    """

    decisions: dict[str, tuple[BearingDecision, ...]]
    counters: StreamCounters
    last_diagnosis: dict[str, Diagnosis]

    @property
    def final(self) -> dict[str, BearingDecision]:
        """Last decision of each bearing."""
        return {b: d[-1] for b, d in self.decisions.items() if d}


def run_stream(blocks: Iterable[AccelBlock], rig: RigInfo | Mapping[str, Any], *,
               stream: StreamConfig = StreamConfig(), tracker: TrackerConfig = TrackerConfig(),
               analysis: AnalysisConfig = AnalysisConfig(),
               diagnosis: DiagnosisConfig = DiagnosisConfig(),
               shaft_hz: float | None = None) -> StreamResult:
    """Run the live chain offline: windows, analysis, diagnosis, hysteresis.

    Parameters
    ----------
    blocks : iterable of AccelBlock
        In arrival order (a bag's ``bearing/accel`` messages).
    rig : RigInfo or dict
        The ``bearing/rig`` description.
    stream, tracker : StreamConfig, TrackerConfig
        Windowing and hysteresis.
    analysis : AnalysisConfig
        Analysis options.
    diagnosis : DiagnosisConfig
        Detection options.
    shaft_hz : float, optional
        Fallback shaft speed, Hz, when the rig gives none.

    Returns
    -------
    StreamResult
    """
    info = rig if isinstance(rig, RigInfo) else RigInfo.from_dict(rig)
    envelope = EnvelopeStage(stream, analysis)
    envelope.units = info.units
    diag = DiagnosisStage(tracker, diagnosis)
    diag.fallback_shaft_hz = shaft_hz
    diag.set_rig(info)
    decisions: dict[str, list[BearingDecision]] = {b: [] for b in info.bearings}
    last: dict[str, Diagnosis] = {}
    for block in blocks:
        for w in envelope.push(block, 0.0):
            out = diag.diagnose(w.analysis, window_seq=w.window.window_seq,
                                stamp_ns=w.window.stamp_ns, now=0.0)
            for bearing, dec in out.decisions.items():
                decisions[bearing].append(dec)
                last[bearing] = out.results[bearing].diagnosis
    return StreamResult({b: tuple(d) for b, d in decisions.items()}, envelope.counters, last)
