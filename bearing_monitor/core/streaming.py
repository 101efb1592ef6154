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
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from bearing_monitor.errors import ConfigError, InputError

__all__ = [
    'AccelBlock',
    'BearingDecision',
    'HysteresisTracker',
    'MAX_BLOCK_VALUES',
    'RigInfo',
    'StreamConfig',
    'StreamResult',
    'TrackerConfig',
    'Window',
    'WindowBuffer',
    'diagnose_window',
    'run_stream',
    'transported',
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

    def __post_init__(self) -> None:
        from bearing_monitor.core.bearing import bearing_preset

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
                   source=str(d.get('source', '')))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, the ``/bearing/rig`` payload."""
        return {
            'shaft_hz': self.shaft_hz,
            'sample_rate_hz': self.sample_rate_hz,
            'channels': list(self.channels),
            'units': self.units,
            'bearings': {k: {'preset': v['preset'], 'channels': list(v['channels'])}
                         for k, v in self.bearings.items()},
            'source': self.source,
        }
