"""Streaming chain shared by the live nodes and the offline ``analyze`` of a bag.

Pure (numpy only, no rclpy): blocks of samples in, per-bearing decisions out.

* :class:`AccelBlock` -- one block of the ``/bearing/accel`` stream (validated).
* :class:`WindowBuffer` -- cuts the block stream into analysis windows of a
  fixed duration and overlap, and detects lost and out-of-order blocks from
  the block sequence numbers.
* :class:`RigInfo` -- the ``/bearing/rig`` description (channels per bearing,
  presets, shaft speed).
* :class:`HysteresisTracker` -- declares a bearing fault only after it has
  persisted over ``declare_windows`` windows and clears it the same way.
* :func:`run_stream` -- the whole chain offline, exactly as the envelope and
  diagnosis nodes run it live (including the float32 rounding of the spectra
  the topics carry), so a bag analysed offline and replayed through the nodes
  gives the same decisions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

import numpy as np
import numpy.typing as npt

from bearing_monitor.errors import ConfigError, InputError

__all__ = [
    'AccelBlock',
    'BearingDecision',
    'BearingWindow',
    'HysteresisTracker',
    'MAX_BLOCK_VALUES',
    'RigInfo',
    'StreamConfig',
    'StreamCounters',
    'StreamResult',
    'TrackerConfig',
    'Window',
    'WindowBuffer',
    'analyze_stream_window',
    'channels_from_topics',
    'diagnose_window',
    'run_stream',
    'transported',
    'window_status',
]

#: Largest number of values (channels x samples) accepted in one block: 64 s of
#: 16 channels at 16 kHz. Anything larger is a corrupt size field, not data.
MAX_BLOCK_VALUES = 1 << 24
#: Largest sample rate accepted, Hz (a vibration sensor stream, not RF).
MAX_SAMPLE_RATE_HZ = 10.0e6


def _check_names(names: Sequence[str], what: str) -> tuple[str, ...]:
    names = tuple(str(n) for n in names)
    if not names:
        msg = f'{what} must name at least one channel (got {names!r})'
        raise InputError(msg)
    for n in names:
        if not n or any(c in n for c in ',;:= \t\n'):
            msg = f'{what}: invalid channel name {n!r} (no empty names, no ,;:= or spaces)'
            raise InputError(msg)
    if len(set(names)) != len(names):
        msg = f'{what}: duplicate channel names {names!r}'
        raise InputError(msg)
    return names


@dataclass(frozen=True)
class AccelBlock:
    """One block of acceleration samples, as carried by ``/bearing/accel``.

    Parameters
    ----------
    data : ndarray, shape (C, N)
        Samples, channel-major, m/s^2 (float64 after validation).
    fs_hz : float
        Sample rate, Hz.
    channel_names : tuple of str
        Name of each of the C rows.
    seq : int
        Block sequence number (>= 0), incremented by one per block by the
        publisher; a gap means lost blocks, a step back an out-of-order block.
    stamp_ns : int
        Time of the block's last sample on the publisher's clock, ns.

    Raises
    ------
    InputError
        Wrong shape, a size above :data:`MAX_BLOCK_VALUES`, non-finite
        samples, a non-positive sample rate or sequence number, bad names.
    """

    data: npt.NDArray[np.float64]
    fs_hz: float
    channel_names: tuple[str, ...]
    seq: int
    stamp_ns: int

    def __post_init__(self) -> None:
        names = _check_names(self.channel_names, 'channel_names')
        object.__setattr__(self, 'channel_names', names)
        data = np.asarray(self.data)
        if data.ndim != 2 or data.shape[0] != len(names) or data.shape[1] < 1:
            msg = (f'block data must have shape ({len(names)}, N >= 1) for channels '
                   f'{",".join(names)} (got shape {data.shape})')
            raise InputError(msg)
        if data.size > MAX_BLOCK_VALUES:
            msg = f'block of {data.size} values exceeds the limit {MAX_BLOCK_VALUES}'
            raise InputError(msg)
        data = np.ascontiguousarray(data, dtype=np.float64)
        if not np.all(np.isfinite(data)):
            bad = [names[i] for i in range(len(names)) if not np.all(np.isfinite(data[i]))]
            msg = f'block seq {self.seq}: non-finite samples in channel(s) {", ".join(bad)}'
            raise InputError(msg)
        object.__setattr__(self, 'data', data)
        fs = self.fs_hz
        if not isinstance(fs, (int, float)) or not math.isfinite(fs) \
                or not 0.0 < fs <= MAX_SAMPLE_RATE_HZ:
            msg = f'fs_hz must be in (0, {MAX_SAMPLE_RATE_HZ:g}] Hz (got {fs!r})'
            raise InputError(msg)
        object.__setattr__(self, 'fs_hz', float(fs))
        for key in ('seq', 'stamp_ns'):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                msg = f'{key} must be an integer >= 0 (got {value!r})'
                raise InputError(msg)
            object.__setattr__(self, key, int(value))

    @property
    def n_samples(self) -> int:
        """Number of samples per channel N."""
        return int(self.data.shape[1])


@dataclass(frozen=True)
class RigInfo:
    """What the ``/bearing/rig`` topic says about the machine.

    Parameters
    ----------
    bearings : mapping
        ``{bearing_name: {'preset': '6206', 'channels': ('s1', 's2')}}``; every
        preset must be known to :func:`bearing_monitor.core.bearing.bearing_preset`.
    shaft_hz : float or None
        Shaft rotation frequency, Hz (None when unknown).
    sample_rate_hz : float or None
        Sample rate of the accel stream, Hz (informative: the stream itself
        carries it in every block).
    channels : tuple of str
        All channel names of the stream, in block row order.
    units : str
        ``'m/s^2'`` or ``'g'``.
    source : str
        Where the data come from (``'simulator'``, a file path ...).
    signature : str
        How a bearing fault shows in this stream: ``'envelope'`` (impacts
        ringing a structural resonance: real machines, the contact model) or
        ``'spectrum'`` (lines in the raw spectrum: the paper's rigid-rotor
        model, which has no resonance to demodulate, paper Fig. 9). With
        ``'spectrum'`` the diagnosis also scores the raw spectrum.

    Raises
    ------
    InputError
        Unknown preset, a bearing channel missing from ``channels``, a
        non-positive shaft speed, an empty bearing list.
    """

    bearings: Mapping[str, Mapping[str, Any]]
    shaft_hz: float | None = None
    sample_rate_hz: float | None = None
    channels: tuple[str, ...] = ()
    units: str = 'm/s^2'
    source: str = ''
    signature: str = 'envelope'

    def __post_init__(self) -> None:
        from bearing_monitor.core.bearing import bearing_preset

        if self.signature not in ('envelope', 'spectrum'):
            msg = f"rig signature must be 'envelope' or 'spectrum' (got {self.signature!r})"
            raise InputError(msg)

        if not isinstance(self.bearings, Mapping) or not self.bearings:
            msg = f'rig bearings must be a non-empty mapping (got {self.bearings!r})'
            raise InputError(msg)
        channels = _check_names(self.channels, 'rig channels') if self.channels else ()
        object.__setattr__(self, 'channels', channels)
        clean: dict[str, dict[str, Any]] = {}
        for name, spec in self.bearings.items():
            if not isinstance(spec, Mapping):
                msg = f'rig bearing {name!r} must be a mapping (got {spec!r})'
                raise InputError(msg)
            try:
                bearing_preset(str(spec.get('preset', '')))
            except ValueError as exc:
                msg = f'rig bearing {name!r}: {exc}'
                raise InputError(msg) from exc
            chans = spec.get('channels', ())
            if isinstance(chans, str):
                chans = tuple(c for c in chans.split(',') if c)
            chans = _check_names(chans, f'rig bearing {name!r} channels')
            missing = [c for c in chans if channels and c not in channels]
            if missing:
                msg = (f'rig bearing {name!r} channels {missing} are not among the stream '
                       f'channels {list(channels)}')
                raise InputError(msg)
            clean[str(name)] = {'preset': str(spec['preset']), 'channels': chans}
        object.__setattr__(self, 'bearings', clean)
        for key in ('shaft_hz', 'sample_rate_hz'):
            value = getattr(self, key)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                msg = f'rig {key} must be a finite number > 0 or null (got {value!r})'
                raise InputError(msg)
            object.__setattr__(self, key, float(value))
        if self.units not in ('m/s^2', 'g'):
            msg = f"rig units must be 'm/s^2' or 'g' (got {self.units!r})"
            raise InputError(msg)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> 'RigInfo':
        """Build from the JSON object of ``/bearing/rig`` (unknown keys are ignored)."""
        if not isinstance(d, Mapping):
            msg = f'rig description must be a JSON object (got {type(d).__name__})'
            raise InputError(msg)
        if 'bearings' not in d:
            msg = f"rig description lacks 'bearings' (keys: {sorted(d)})"
            raise InputError(msg)
        return cls(bearings=d['bearings'], shaft_hz=d.get('shaft_hz'),
                   sample_rate_hz=d.get('sample_rate_hz'),
                   channels=tuple(d.get('channels') or ()), units=str(d.get('units', 'm/s^2')),
                   source=str(d.get('source', '')),
                   signature=str(d.get('signature', 'envelope')))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, the ``/bearing/rig`` payload.

        ``signature`` is written only when it is not the default ``'envelope'``,
        so rig payloads (and bags) of envelope streams keep their earlier form.
        """
        out = {
            'shaft_hz': self.shaft_hz,
            'sample_rate_hz': self.sample_rate_hz,
            'channels': list(self.channels),
            'units': self.units,
            'bearings': {k: {'preset': v['preset'], 'channels': list(v['channels'])}
                         for k, v in self.bearings.items()},
            'source': self.source,
        }
        if self.signature != 'envelope':
            out['signature'] = self.signature
        return out


# ------------------------------------------------------------------ windows
def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        msg = f'{name} must be a finite number (got {value!r})'
        raise ConfigError(msg)
    return float(value)


@dataclass(frozen=True)
class StreamConfig:
    """How the block stream is cut into analysis windows.

    Parameters
    ----------
    window_s : float
        Window duration, s, in (0, 60]. The window holds round(window_s * fs)
        samples, fs taken from the stream; its envelope-spectrum resolution is
        1 / window_s Hz.
    overlap : float
        Fraction of a window shared with the next one, in [0, 0.95]; the hop
        is window * (1 - overlap) samples (at least one).
    """

    window_s: float = 1.0
    overlap: float = 0.5

    def __post_init__(self) -> None:
        w = _number('window_s', self.window_s)
        if not 0.0 < w <= 60.0:
            msg = f'window_s must be in (0, 60] s (got {self.window_s!r})'
            raise ConfigError(msg)
        o = _number('overlap', self.overlap)
        if not 0.0 <= o <= 0.95:
            msg = f'overlap must be in [0, 0.95] (got {self.overlap!r})'
            raise ConfigError(msg)
        object.__setattr__(self, 'window_s', w)
        object.__setattr__(self, 'overlap', o)

    def window_samples(self, fs_hz: float) -> int:
        """Samples per window at sample rate ``fs_hz`` (Hz); at least 16.

        The analysis core needs at least 0.5 s (2 Hz resolution); shorter
        windows come out with sensor status ``too_short``.
        """
        return max(16, int(round(self.window_s * fs_hz)))

    def hop_samples(self, fs_hz: float) -> int:
        """Samples between the starts of consecutive windows."""
        return max(1, int(round(self.window_samples(fs_hz) * (1.0 - self.overlap))))


@dataclass(frozen=True)
class Window:
    """One analysis window cut from the block stream.

    Attributes
    ----------
    data : ndarray, shape (C, W)
        Samples, m/s^2.
    fs_hz : float
    channel_names : tuple of str
    window_seq : int
        Window counter (0, 1, 2 ...) of this buffer.
    stamp_ns : int
        Time of the window's last sample, ns (interpolated inside its block).
    last_block_seq : int
        Sequence number of the block holding the last sample.
    lost_blocks, out_of_order_blocks : int
        Cumulative counts since the buffer was created.
    """

    data: npt.NDArray[np.float64]
    fs_hz: float
    channel_names: tuple[str, ...]
    window_seq: int
    stamp_ns: int
    last_block_seq: int
    lost_blocks: int
    out_of_order_blocks: int


@dataclass
class StreamCounters:
    """What a :class:`WindowBuffer` has seen (cumulative)."""

    blocks: int = 0
    lost_blocks: int = 0
    out_of_order_blocks: int = 0
    restarts: int = 0
    format_changes: int = 0
    windows: int = 0


class WindowBuffer:
    """Cut a stream of :class:`AccelBlock` into overlapping windows.

    Sequence numbers tell what happened between two blocks: ``seq == last+1``
    is the normal case; a jump forward means ``seq - last - 1`` blocks were
    lost, and the partial window is dropped (a window across a gap would
    smear the spectrum); a step back with an older stamp is an out-of-order or
    duplicate block and is dropped; a step back with a newer stamp is a
    publisher restart (buffer reset). A change of channels or sample rate also
    resets the buffer.

    Parameters
    ----------
    config : StreamConfig
    """

    def __init__(self, config: StreamConfig = StreamConfig()) -> None:
        self.config = config
        self.counters = StreamCounters()
        self._chunks: list[npt.NDArray[np.float64]] = []
        self._n = 0
        self._last_seq: int | None = None
        self._last_stamp = 0
        self._format: tuple[float, tuple[str, ...]] | None = None
        self._window_seq = 0

    def reset(self) -> None:
        """Drop buffered samples (keeps counters and the window counter)."""
        self._chunks = []
        self._n = 0

    def push(self, block: AccelBlock) -> list[Window]:
        """Add one block; return the windows it completes (often none)."""
        c = self.counters
        fmt = (block.fs_hz, block.channel_names)
        if self._format is not None and fmt != self._format:
            c.format_changes += 1
            self.reset()
            self._last_seq = None
        self._format = fmt
        if self._last_seq is not None:
            expected = self._last_seq + 1
            if block.seq < expected:
                if block.stamp_ns <= self._last_stamp:
                    c.out_of_order_blocks += 1
                    return []
                c.restarts += 1
                self.reset()
            elif block.seq > expected:
                c.lost_blocks += block.seq - expected
                self.reset()
        c.blocks += 1
        self._last_seq = block.seq
        self._last_stamp = block.stamp_ns
        self._chunks.append(block.data)
        self._n += block.n_samples
        w = self.config.window_samples(block.fs_hz)
        hop = self.config.hop_samples(block.fs_hz)
        out: list[Window] = []
        while self._n >= w:
            buf = self._chunks[0] if len(self._chunks) == 1 else np.concatenate(self._chunks, 1)
            after = self._n - w  # samples in the buffer after the window's last one
            stamp = block.stamp_ns - int(round(after * 1e9 / block.fs_hz))
            out.append(Window(buf[:, :w].copy(), block.fs_hz, block.channel_names,
                              self._window_seq, max(0, stamp), block.seq, c.lost_blocks,
                              c.out_of_order_blocks))
            self._window_seq += 1
            c.windows += 1
            rest = buf[:, min(hop, self._n):]
            self._chunks = [rest] if rest.shape[1] else []
            self._n = rest.shape[1]
        return out


# ------------------------------------------------------------------ tracker
LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')

#: fault -> key of FaultFrequencies giving its expected line
FAULT_KEYS = {'outer_race': 'bpfo_hz', 'inner_race': 'bpfi_hz', 'ball': 'two_bsf_hz',
              'cage': 'ftf_hz'}


@dataclass(frozen=True)
class TrackerConfig:
    """Hysteresis of the per-bearing decision.

    Parameters
    ----------
    declare_windows : int
        Consecutive windows showing the same fault before it is declared (1..100).
    clear_windows : int
        Consecutive windows without it before a declared fault is cleared (1..100).
    min_confidence : float
        A window counts as showing a fault only with confidence >= this, [0, 1].
    error_zones : tuple of str
        ISO 20816 zones that turn a declared fault from WARN into ERROR.
    """

    declare_windows: int = 3
    clear_windows: int = 3
    min_confidence: float = 0.5
    error_zones: tuple[str, ...] = ('C', 'D')

    def __post_init__(self) -> None:
        for key in ('declare_windows', 'clear_windows'):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 100:
                msg = f'{key} must be an integer in [1, 100] (got {v!r})'
                raise ConfigError(msg)
        c = _number('min_confidence', self.min_confidence)
        if not 0.0 <= c <= 1.0:
            msg = f'min_confidence must be in [0, 1] (got {self.min_confidence!r})'
            raise ConfigError(msg)
        zones = tuple(self.error_zones)
        if any(z not in ('A', 'B', 'C', 'D') for z in zones):
            msg = f'error_zones must be ISO 20816 zones among A, B, C, D (got {zones!r})'
            raise ConfigError(msg)
        object.__setattr__(self, 'error_zones', zones)


@dataclass(frozen=True)
class BearingDecision:
    """State of one bearing after a window (what ``/diagnostics`` reports).

    Attributes
    ----------
    bearing : str
        Bearing name (``'front'``).
    level : str
        ``'OK'``, ``'WARN'``, ``'ERROR'`` (``'STALE'`` is set by the node).
    fault : str
        Declared fault (``'none'`` until it persisted ``declare_windows``).
    frequency_hz, expected_hz : float or None
        Found and kinematically expected frequency of the declared fault, Hz.
    confidence : float
    candidate : str
        What this window alone shows.
    streak : int
        Consecutive windows the candidate has been seen (toward a change).
    iso_zone : str
    velocity_rms_mm_s : float
    band_hz : tuple of float
    sensor_status : str
    message : str
        One human sentence.
    window_seq : int
    stamp_ns : int
    """

    bearing: str
    level: str
    fault: str
    frequency_hz: float | None
    expected_hz: float | None
    confidence: float
    candidate: str
    streak: int
    iso_zone: str
    velocity_rms_mm_s: float
    band_hz: tuple[float, float]
    sensor_status: str
    message: str
    window_seq: int = 0
    stamp_ns: int = 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = dict(self.__dict__)
        d['band_hz'] = list(self.band_hz)
        return d


def _fault_words(fault: str) -> str:
    return fault.replace('_', ' ') + ' fault'


@dataclass
class _Track:
    declared: str = 'none'
    pending: str = 'none'
    streak: int = 0
    frequency_hz: float | None = None
    confidence: float = 0.0


class HysteresisTracker:
    """Per-bearing fault declaration with persistence (hysteresis).

    A fault is declared after ``declare_windows`` consecutive windows whose
    diagnosis shows it with ``confidence >= min_confidence``, and cleared
    after ``clear_windows`` consecutive windows that do not; a different
    fault replaces a declared one only after persisting the same way. Sensor
    problems do not change the declared fault; they raise the level to WARN.
    """

    def __init__(self, config: TrackerConfig = TrackerConfig()) -> None:
        self.config = config
        self._tracks: dict[str, _Track] = {}

    def reset(self, bearing: str | None = None) -> None:
        """Forget the state of one bearing (or of all)."""
        if bearing is None:
            self._tracks.clear()
        else:
            self._tracks.pop(bearing, None)

    def update(self, bearing: str, diagnosis: Any, *, expected: Mapping[str, float] | None = None,
               note: str = '', window_seq: int = 0, stamp_ns: int = 0) -> BearingDecision:
        """Feed one window's :class:`~bearing_monitor.core.analysis.Diagnosis` of a bearing.

        Parameters
        ----------
        bearing : str
        diagnosis : Diagnosis
            Uses ``fault``, ``frequency_hz``, ``confidence``, ``band_hz``,
            ``severity`` and ``sensor_status``.
        expected : mapping, optional
            Kinematic frequencies (``FaultFrequencies.as_dict()``), Hz, to
            report the expected line of the declared fault.
        note : str, optional
            Appended to the message (e.g. a line attributed to another bearing).
        window_seq, stamp_ns : int
            Copied into the decision.
        """
        cfg = self.config
        t = self._tracks.setdefault(bearing, _Track())
        conf = float(diagnosis.confidence)
        shows = diagnosis.fault if (diagnosis.fault != 'none' and conf >= cfg.min_confidence
                                    and diagnosis.frequency_hz is not None) else 'none'
        if shows == t.declared:
            t.pending, t.streak = shows, 0
            if shows != 'none':
                t.frequency_hz, t.confidence = float(diagnosis.frequency_hz), conf
        else:
            if shows == t.pending:
                t.streak += 1
            else:
                t.pending, t.streak = shows, 1
            need = cfg.declare_windows if shows != 'none' else cfg.clear_windows
            if t.streak >= need:
                t.declared, t.streak = shows, 0
                if shows != 'none':
                    t.frequency_hz, t.confidence = float(diagnosis.frequency_hz), conf
                else:
                    t.frequency_hz, t.confidence = None, 0.0
        severity = dict(getattr(diagnosis, 'severity', {}) or {})
        zone = str(severity.get('iso_zone', '') or '')
        vel = float(severity.get('velocity_rms_mm_s', math.nan))
        sensor = str(diagnosis.sensor_status)
        exp_hz = None
        if t.declared != 'none' and expected is not None:
            key = FAULT_KEYS.get(t.declared)
            exp_hz = float(expected[key]) if key and key in expected else None
        zone_txt = f'zone {zone}' if zone else 'zone unknown'
        if t.declared != 'none':
            level = 'ERROR' if zone in cfg.error_zones else 'WARN'
            message = (f'{_fault_words(t.declared)}, {t.frequency_hz:.1f} Hz, '
                       f'confidence {t.confidence:.2f}')
        else:
            level = 'OK'
            message = f'no fault ({zone_txt})'
            if t.pending != 'none' and t.streak:
                message += (f'; {t.pending.replace("_", " ")} seen in {t.streak} of '
                            f'{cfg.declare_windows} windows')
        if sensor != 'ok':
            level = 'ERROR' if level == 'ERROR' else 'WARN'
            message += f'; sensor status {sensor}'
        if note:
            message += f'; {note}'
        band = tuple(float(b) for b in diagnosis.band_hz)
        return BearingDecision(bearing=bearing, level=level, fault=t.declared,
                               frequency_hz=t.frequency_hz, expected_hz=exp_hz,
                               # For 'none' the confidence is that of the window's own
                               # abstention; a fault not yet declared is no confidence
                               # in 'none'.
                               confidence=(t.confidence if t.declared != 'none'
                                           else conf if diagnosis.fault == 'none' else 0.0),
                               candidate=shows, streak=t.streak, iso_zone=zone,
                               velocity_rms_mm_s=vel, band_hz=band, sensor_status=sensor,
                               message=message, window_seq=window_seq, stamp_ns=stamp_ns)


# ----------------------------------------------------- the chain, shared
def transported(channel: Any) -> Any:
    """A ChannelAnalysis as the diagnosis node rebuilds it from the topics.

    The spectra and the band travel as float32 (``std_msgs/Float32MultiArray``);
    the scalar fields travel exactly (JSON); the kurtogram does not travel.
    """
    def f32(a: Any) -> npt.NDArray[np.float64]:
        return np.asarray(a, dtype=np.float32).astype(np.float64)

    band = f32(channel.band_hz)
    return replace(channel, spectrum=f32(channel.spectrum),
                   envelope_spectrum=f32(channel.envelope_spectrum),
                   band_hz=(float(band[0]), float(band[1])), kurtogram=None)


def analyze_stream_window(window: Window, *, config: Any = None, units: str = 'm/s^2') -> Any:
    """Analyse one window and round it as the topics carry it.

    Parameters
    ----------
    window : Window
    config : AnalysisConfig, optional
    units : str
        ``'m/s^2'`` or ``'g'``.

    Returns
    -------
    WindowAnalysis
        With every channel passed through :func:`transported`.
    """
    from bearing_monitor.core.analysis import AnalysisConfig, WindowAnalysis, analyze_window

    result = analyze_window(window.data, fs_hz=window.fs_hz, channel_names=window.channel_names,
                            config=config if config is not None else AnalysisConfig(),
                            units=units)
    return WindowAnalysis(channels=tuple(transported(ch) for ch in result.channels))


def _json_float(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def window_status(window: Window, analysis: Any) -> dict[str, Any]:
    """The ``/bearing/window_status`` JSON object of one analysed window."""
    return {
        'window_seq': window.window_seq,
        'stamp_ns': window.stamp_ns,
        'fs_hz': window.fs_hz,
        'n_samples': int(window.data.shape[1]),
        'last_block_seq': window.last_block_seq,
        'lost_blocks': window.lost_blocks,
        'out_of_order_blocks': window.out_of_order_blocks,
        'channels': {ch.name: {
            'fs_hz': ch.fs_hz, 'n_samples': ch.n_samples, 'sensor_status': ch.sensor_status,
            'sensor_detail': ch.sensor_detail, 'kurtosis': _json_float(ch.kurtosis),
            'velocity_rms_mm_s': _json_float(ch.velocity_rms_mm_s), 'iso_zone': ch.iso_zone,
            'spectrum_df_hz': ch.spectrum_df_hz, 'envelope_df_hz': ch.envelope_df_hz,
        } for ch in analysis.channels},
    }


def channels_from_topics(status: Mapping[str, Any], spectrum: Any, envelope: Any,
                         bands: Any) -> Any:
    """Rebuild the WindowAnalysis from one window's four messages (decoded).

    Parameters
    ----------
    status : mapping
        The ``/bearing/window_status`` object.
    spectrum, envelope : SpectrumBlock
        Decoded ``/bearing/spectrum`` and ``/bearing/envelope_spectrum``.
    bands : BandBlock
        Decoded ``/bearing/band``.

    Raises
    ------
    InputError
        When the four messages disagree on the channels or the window.
    """
    from bearing_monitor.core.analysis import ChannelAnalysis, WindowAnalysis

    names = spectrum.channel_names
    if envelope.channel_names != names or bands.channel_names != names:
        msg = (f'window {status.get("window_seq")}: channel names differ between spectrum '
               f'{names}, envelope {envelope.channel_names} and band {bands.channel_names}')
        raise InputError(msg)
    chans = status.get('channels')
    if not isinstance(chans, Mapping) or set(chans) != set(names):
        msg = f'window_status channels {sorted(chans or {})} do not match spectra {list(names)}'
        raise InputError(msg)
    out = []
    for i, name in enumerate(names):
        c = chans[name]
        try:
            out.append(ChannelAnalysis(
                name=name, fs_hz=float(c['fs_hz']), n_samples=int(c['n_samples']),
                sensor_status=str(c['sensor_status']), sensor_detail=str(c['sensor_detail']),
                spectrum_df_hz=spectrum.df_hz, spectrum=spectrum.data[i],
                envelope_df_hz=envelope.df_hz, envelope_spectrum=envelope.data[i],
                band_hz=(float(bands.bands[i, 0]), float(bands.bands[i, 1])),
                kurtosis=math.nan if c['kurtosis'] is None else float(c['kurtosis']),
                velocity_rms_mm_s=(math.nan if c['velocity_rms_mm_s'] is None
                                   else float(c['velocity_rms_mm_s'])),
                iso_zone=str(c['iso_zone']), kurtogram=None))
        except (KeyError, TypeError) as exc:
            msg = f'window_status channel {name!r} lacks or mistypes a field ({exc!r})'
            raise InputError(msg) from None
    return WindowAnalysis(channels=tuple(out))


class BearingWindow(NamedTuple):
    """One bearing's result for one window, as :func:`diagnose_window` gives it.

    Attributes
    ----------
    diagnosis : Diagnosis
        The bearing's diagnosis on its own channels (fault ``'none'`` when its
        line was attributed to another bearing).
    expected : dict
        Kinematic frequencies of the bearing (``FaultFrequencies.as_dict()``), Hz.
    note : str
        Why a line seen here is not this bearing's fault ('' otherwise).
    """

    diagnosis: Any
    expected: dict[str, float]
    note: str = ''


#: A fault line seen on several bearings at the same frequency belongs to the
#: bearing whose sensors vibrate most above :data:`HF_FLOOR_HZ`; on another
#: bearing it counts as transmitted when that bearing's high-frequency RMS is
#: below this fraction of the strongest one's (0.5 = -6 dB).
TRANSMISSION_RATIO = 0.5
#: Two bearings' lines are the same physical line within this relative distance.
SAME_LINE_TOLERANCE = 0.01
#: Lower edge of the high-frequency band whose RMS locates the impacts, Hz
#: (capped at a quarter of the sample rate for slowly sampled data).
HF_FLOOR_HZ = 1000.0


def _hf_rms(channels: Sequence[Any]) -> float:
    """Largest high-frequency RMS of a bearing's valid channels (input units)."""
    best = 0.0
    for ch in channels:
        if ch.sensor_status != 'ok' or ch.spectrum.size == 0:
            continue
        lo = min(HF_FLOOR_HZ, 0.25 * ch.fs_hz)
        k0 = int(math.ceil(lo / ch.spectrum_df_hz))
        amp = np.asarray(ch.spectrum[k0:], dtype=np.float64)
        best = max(best, float(np.sqrt(0.5 * np.dot(amp, amp))))
    return best


def _attribute_shared_lines(results: dict[str, BearingWindow], strength: dict[str, float],
                            ratio: float, tolerance: float) -> dict[str, BearingWindow]:
    """Keep a fault only on the bearing whose sensors see the impacts strongest.

    A defect's impacts travel through the shaft and the frame to every sensor,
    so the neighbour of a faulty bearing shows the same envelope line, weaker
    in absolute terms but often as prominent over its quieter background. The
    sensor nearest the defect sees the most high-frequency energy (the
    transfer path attenuates it: Randall & Antoni 2011, sec. 2); a bearing
    showing the same fault at the same frequency with less than ``ratio``
    times the strongest high-frequency RMS is reported healthy, with a note
    saying where the line belongs. Two comparably strong bearings both keep it.
    """
    faulty = {b: r for b, r in results.items()
              if r.diagnosis.fault != 'none' and r.diagnosis.frequency_hz is not None}
    out = dict(results)
    for bearing, r in faulty.items():
        f = float(r.diagnosis.frequency_hz)
        for other, o in faulty.items():
            if other == bearing or o.diagnosis.fault != r.diagnosis.fault:
                continue
            if abs(float(o.diagnosis.frequency_hz) - f) > tolerance * f:
                continue
            if strength[bearing] < ratio * strength[other]:
                fault_words = r.diagnosis.fault.replace('_', ' ')
                db = 20.0 * math.log10(max(strength[bearing], 1e-300) / strength[other])
                note = (f'{fault_words} line at {f:.1f} Hz transmitted from {other} '
                        f'({db:.0f} dB weaker above {HF_FLOOR_HZ:.0f} Hz)')
                out[bearing] = BearingWindow(
                    replace(r.diagnosis, fault='none', frequency_hz=None, confidence=0.0),
                    r.expected, note)
                break
    return out


def diagnose_window(analysis: Any, rig: RigInfo, *, config: Any = None,
                    shaft_hz: float | None = None,
                    transmission_ratio: float = TRANSMISSION_RATIO
                    ) -> dict[str, BearingWindow]:
    """Diagnose each bearing of the rig on its own channels.

    A line found on several bearings at the same frequency is kept only on
    the bearing whose sensors vibrate most at high frequency (see
    :data:`TRANSMISSION_RATIO`): the healthy neighbour of a faulty bearing is
    not declared faulty.

    Parameters
    ----------
    analysis : WindowAnalysis
    rig : RigInfo
    config : DiagnosisConfig, optional
    shaft_hz : float, optional
        Used when the rig does not give the shaft speed, Hz.
    transmission_ratio : float, optional
        High-frequency RMS fraction below which a shared line counts as
        transmitted, (0, 1].

    Returns
    -------
    dict
        ``{bearing: BearingWindow}`` for the bearings whose channels are
        present in the window.

    Raises
    ------
    InputError
        No shaft speed known.
    """
    from bearing_monitor.core.analysis import DiagnosisConfig, WindowAnalysis, diagnose
    from bearing_monitor.core.bearing import bearing_preset

    f_r = rig.shaft_hz if rig.shaft_hz is not None else shaft_hz
    if f_r is None:
        msg = 'shaft speed unknown: the rig gives none and no shaft_hz fallback is set'
        raise InputError(msg)
    if not 0.0 < transmission_ratio <= 1.0:
        msg = f'transmission_ratio must be in (0, 1] (got {transmission_ratio!r})'
        raise ConfigError(msg)
    cfg = config if config is not None else DiagnosisConfig()
    if rig.signature == 'spectrum' and not cfg.raw_spectrum:
        cfg = replace(cfg, raw_spectrum=True)
    by_name = {ch.name: ch for ch in analysis.channels}
    out = {}
    strength = {}
    for bearing, spec in rig.bearings.items():
        chans = tuple(by_name[c] for c in spec['channels'] if c in by_name)
        if not chans:
            continue
        geometry = bearing_preset(spec['preset'])
        d = diagnose(WindowAnalysis(channels=chans), bearing=geometry, shaft_hz=f_r, config=cfg)
        out[bearing] = BearingWindow(d, geometry.frequencies(f_r).as_dict())
        strength[bearing] = _hf_rms(chans)
    return _attribute_shared_lines(out, strength, transmission_ratio, SAME_LINE_TOLERANCE)


@dataclass
class StreamResult:
    """What :func:`run_stream` returns.

    Attributes
    ----------
    decisions : dict
        ``{bearing: [BearingDecision per window]}``.
    counters : StreamCounters
        Blocks, windows, lost and out-of-order blocks.
    last_diagnosis : dict
        ``{bearing: Diagnosis}`` of the last window (its evidence and channels).
    """

    decisions: dict[str, list[BearingDecision]] = field(default_factory=dict)
    counters: StreamCounters = field(default_factory=StreamCounters)
    last_diagnosis: dict[str, Any] = field(default_factory=dict)

    @property
    def final(self) -> dict[str, BearingDecision]:
        """Last decision of each bearing."""
        return {b: d[-1] for b, d in self.decisions.items() if d}


def run_stream(blocks: Iterable[AccelBlock], rig: RigInfo | Mapping[str, Any], *,
               stream: StreamConfig = StreamConfig(), tracker: TrackerConfig = TrackerConfig(),
               analysis: Any = None, diagnosis: Any = None,
               shaft_hz: float | None = None) -> StreamResult:
    """Run the live chain offline: windows, analysis, diagnosis, hysteresis.

    The envelope node does ``WindowBuffer.push`` -> :func:`analyze_stream_window`;
    the diagnosis node rebuilds the same WindowAnalysis from the topics and runs
    :func:`diagnose_window` -> :class:`HysteresisTracker`. This function does the
    same in one loop, so a bag analysed here gives the decisions a replay
    through the nodes gives.

    Parameters
    ----------
    blocks : iterable of AccelBlock
        In arrival order (a bag's ``/bearing/accel`` messages).
    rig : RigInfo or dict
        The ``/bearing/rig`` description.
    stream, tracker : StreamConfig, TrackerConfig
    analysis : AnalysisConfig, optional
    diagnosis : DiagnosisConfig, optional
    shaft_hz : float, optional
        Fallback shaft speed, Hz, when the rig gives none.

    Returns
    -------
    StreamResult
    """
    info = rig if isinstance(rig, RigInfo) else RigInfo.from_dict(rig)
    buf = WindowBuffer(stream)
    track = HysteresisTracker(tracker)
    result = StreamResult(decisions={b: [] for b in info.bearings}, counters=buf.counters)
    for block in blocks:
        for window in buf.push(block):
            wa = analyze_stream_window(window, config=analysis, units=info.units)
            for bearing, bw in diagnose_window(wa, info, config=diagnosis,
                                               shaft_hz=shaft_hz).items():
                result.decisions[bearing].append(track.update(
                    bearing, bw.diagnosis, expected=bw.expected, note=bw.note,
                    window_seq=window.window_seq, stamp_ns=window.stamp_ns))
                result.last_diagnosis[bearing] = bw.diagnosis
    return result
