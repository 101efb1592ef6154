"""Load a vibration recording from a file into one in-memory form.

Formats (docs/CONTRACTS.md section 2):

``.mat``
    CWRU Bearing Data Center files: ``X<rec>_DE_time`` / ``X<rec>_FE_time``
    (/ ``_BA_time``) in g and ``X<rec>RPM``; 12 kHz unless ``fs_hz`` says.
``.csv``, ``.txt`` or no extension
    Delimited text, one column per channel (comma, tab or spaces), like the
    IMS files; ``fs_hz`` required; values taken as g.
``.wav``
    Sample rate from the file; integer samples scaled to [-1, 1).
``.npy`` / ``.npz``
    An array (channels x samples, or samples x channels when taller than
    wide); an ``.npz`` may also hold ``fs_hz``, ``shaft_hz`` or ``rpm``,
    ``units`` and ``channel_names``.
bag directory (holds ``metadata.yaml``)
    Delegated to :func:`bearing_monitor.bag.reader.read_recording`.
"""

from __future__ import annotations

import math
import pathlib
import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from bearing_monitor.core.bearing import bearing_preset
from bearing_monitor.errors import InputError

__all__ = ['Recording', 'load_recording', 'CWRU_FS_HZ', 'UNITS']

#: Units a caller may declare for the samples (``--units``).
UNITS = ('m/s^2', 'g')

#: Sample rate of the CWRU 12 kHz drive-end data set, Hz.
CWRU_FS_HZ = 12000.0

_CWRU_BEARINGS = {'DE': ('drive_end', '6205'), 'FE': ('fan_end', '6203')}


@dataclass(frozen=True)
class Recording:
    """A multi-channel vibration recording.

    Attributes
    ----------
    data : ndarray, shape (C, N)
        Samples, float64.
    fs_hz : float
        Sample rate, Hz.
    channel_names : tuple of str
        C names.
    units : str
        ``'m/s^2'``, ``'g'``, or ``'unknown'`` (a .wav or bare array).
    shaft_hz : float or None
        Shaft speed when the file (or the caller) gives it, Hz.
    bearings : dict
        ``{name: {'preset': str or None, 'channels': [...]}}``.
    source : str
        File path.
    """

    data: npt.NDArray[np.float64]
    fs_hz: float
    channel_names: tuple[str, ...]
    units: str
    shaft_hz: float | None
    bearings: dict[str, dict] = field(default_factory=dict)
    source: str = ''


def _positive_or_none(name: str, value: float | None) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        msg = f'{name} must be a number (got {value!r})'
        raise InputError(msg) from None
    if not math.isfinite(v) or v <= 0:
        msg = f'{name} must be finite and > 0 (got {value!r})'
        raise InputError(msg)
    return v


def _mat_vector(path: pathlib.Path, key: str, value: Any) -> npt.NDArray[np.float64]:
    """A MATLAB variable as a real float vector (a column or a row, nothing else)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in 'biuf':
        kind = 'complex' if arr.dtype.kind == 'c' else f'not numeric ({arr.dtype})'
        msg = f'{path}: {key} is {kind}: real samples are needed'
        raise InputError(msg)
    if arr.ndim > 2 or (arr.ndim == 2 and min(arr.shape) > 1):
        msg = f'{path}: {key} must be a vector (got shape {arr.shape})'
        raise InputError(msg)
    return arr.astype(np.float64).ravel()


def _load_mat(path: pathlib.Path, channel: str | None) -> tuple[npt.NDArray[np.float64],
                                                                tuple[str, ...], float | None,
                                                                dict]:
    import scipy.io

    try:
        mat = scipy.io.loadmat(str(path))
    except Exception as exc:  # scipy raises several unrelated types for a bad file
        msg = f'{path}: not a readable MATLAB file ({exc})'
        raise InputError(msg) from None
    found: dict[str, npt.NDArray[np.float64]] = {}
    rpm = None
    records: dict[str, set[str]] = {}
    for key, value in mat.items():
        m = re.fullmatch(r'X(\d+)_(DE|FE|BA)_time', key)
        if m:
            records.setdefault(m.group(2), set()).add(m.group(1))
            found[m.group(2)] = _mat_vector(path, key, value)
        elif re.fullmatch(r'X\d+RPM', key):
            rpm_values = _mat_vector(path, key, value)
            if rpm_values.size != 1:
                msg = f'{path}: {key} must hold one speed (got {rpm_values.size} values)'
                raise InputError(msg)
            rpm = float(rpm_values[0])
    several = {c: sorted(r) for c, r in records.items() if len(r) > 1}
    if several:
        msg = f'{path}: several records in one file {several}: which one is meant is unclear'
        raise InputError(msg)
    if not found:
        msg = f'{path}: no X<rec>_DE_time / _FE_time variable (has {sorted(mat)})'
        raise InputError(msg)
    if channel == '*':
        wants = tuple(c for c in ('DE', 'FE', 'BA') if c in found)
        lengths = {c: found[c].size for c in wants}
        if len(set(lengths.values())) != 1:
            msg = f'{path}: channels of different lengths {lengths}; take one with --channels'
            raise InputError(msg)
    else:
        wants = ((channel or 'DE').upper(),)
        if wants[0] not in found:
            msg = f'{path}: channel {wants[0]!r} not in the file (have {sorted(found)})'
            raise InputError(msg)
    bearings = {}
    for want in wants:
        if want in _CWRU_BEARINGS:
            name, preset = _CWRU_BEARINGS[want]
            bearings[name] = {'preset': preset, 'channels': [want]}
    shaft = rpm / 60.0 if rpm else None
    return np.vstack([found[w] for w in wants]), wants, shaft, bearings


def _load_text(path: pathlib.Path, channel: str | None) -> tuple[npt.NDArray[np.float64],
                                                                 tuple[str, ...]]:
    try:
        with open(path, encoding='utf-8', errors='strict') as fh:
            head = fh.readline()
    except (OSError, UnicodeDecodeError) as exc:
        msg = f'{path}: not a readable text file ({exc})'
        raise InputError(msg) from None
    delimiter = ',' if ',' in head else ('\t' if '\t' in head else None)
    cells = [c.strip() for c in (head.split(delimiter) if delimiter else head.split())]
    try:
        [float(c) for c in cells]
        skip, names = 0, None
    except ValueError:
        skip, names = 1, cells
    try:
        with warnings.catch_warnings():
            # An empty or header-only file: numpy warns, the InputError below says it.
            warnings.simplefilter('ignore')
            arr = np.loadtxt(path, delimiter=delimiter, skiprows=skip, ndmin=2,
                             dtype=np.float64)
    except ValueError as exc:
        msg = f'{path}: not numeric delimited text ({exc})'
        raise InputError(msg) from None
    if arr.size == 0:
        msg = f'{path}: no samples'
        raise InputError(msg)
    data = arr.T
    names = tuple(names) if names and len(names) == data.shape[0] else \
        tuple(str(i) for i in range(data.shape[0]))
    if channel is not None:
        try:
            idx = int(channel)
        except ValueError:
            if channel not in names:
                msg = f'{path}: --channel must be a column index 0..{data.shape[0] - 1} ' \
                      f'(got {channel!r})'
                raise InputError(msg) from None
            idx = names.index(channel)
        if not 0 <= idx < data.shape[0]:
            msg = f'{path}: column {idx} out of range (file has {data.shape[0]} columns)'
            raise InputError(msg)
        data, names = data[idx:idx + 1], (names[idx],)
    return data, names


def _pick(data: npt.NDArray[np.float64], names: tuple[str, ...], channel: str | None,
          path: pathlib.Path) -> tuple[npt.NDArray[np.float64], tuple[str, ...]]:
    if channel is None:
        return data, names
    if channel in names:
        i = names.index(channel)
    else:
        try:
            i = int(channel)
        except ValueError:
            msg = f'{path}: no channel {channel!r} (have {list(names)})'
            raise InputError(msg) from None
        if not 0 <= i < len(names):
            msg = f'{path}: channel index {i} out of range (have {len(names)} channels)'
            raise InputError(msg)
    return data[i:i + 1], (names[i],)


_NPZ_META = ('fs_hz', 'shaft_hz', 'rpm', 'units', 'channel_names')


def _npz_samples(path: pathlib.Path, arrays: dict[str, np.ndarray]
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The sample array of an ``.npz`` and its other (metadata) entries.

    ``data`` when present; else the one sample array; several 1-D sample
    arrays of one length are stacked as channels named by their keys.
    """
    if 'data' in arrays:
        return arrays['data'], {k: v for k, v in arrays.items() if k != 'data'}
    samples = [k for k, v in arrays.items()
               if k not in _NPZ_META and v.ndim >= 1 and v.size > 1]
    if not samples:
        msg = f'{path}: no sample array in the archive (keys {list(arrays)})'
        raise InputError(msg)
    meta = {k: v for k, v in arrays.items() if k not in samples}
    if len(samples) == 1:
        return arrays[samples[0]], meta
    shapes = {k: arrays[k].shape for k in samples}
    if len({s for s in shapes.values()}) != 1 or arrays[samples[0]].ndim != 1:
        msg = (f'{path}: several sample arrays {shapes}; store one as "data" or 1-D '
               'arrays of one length (one channel each)')
        raise InputError(msg)
    if 'channel_names' not in meta:
        meta['channel_names'] = np.array(samples)
    return np.vstack([arrays[k] for k in samples]), meta


def _npz_number(path: pathlib.Path, meta: dict[str, np.ndarray], key: str) -> float:
    """A scalar metadata entry of an ``.npz`` (fs_hz, shaft_hz, rpm), finite and > 0."""
    arr = np.asarray(meta[key])
    if arr.size != 1 or arr.dtype.kind not in 'biuf':
        msg = f'{path}: {key} must be one real number (got {arr.dtype} of shape {arr.shape})'
        raise InputError(msg)
    v = float(arr.ravel()[0])
    if not math.isfinite(v) or v <= 0:
        msg = f'{path}: {key} must be finite and > 0 (got {v!r})'
        raise InputError(msg)
    return v


def load_recording(path: str | pathlib.Path, *, fs_hz: float | None = None,
                   rpm: float | None = None, bearing: str | None = None,
                   channel: str | None = None, units: str | None = None) -> Recording:
    """Read a recording file (or bag directory).

    Parameters
    ----------
    path : str or Path
        File or bag directory.
    fs_hz : float, optional
        Sample rate, Hz; required for text and ``.npy`` files, overrides
        the CWRU default of 12 kHz for ``.mat`` files.
    rpm : float, optional
        Shaft speed, rev/min; overrides the file's.
    bearing : str, optional
        Bearing preset for every channel (see
        :data:`bearing_monitor.core.bearing.PRESETS`); overrides the file's.
    channel : str, optional
        ``DE`` / ``FE`` / ``BA`` for ``.mat``; a column index (or header
        name) for text; a name or index otherwise; ``'*'`` for a ``.mat``
        keeps all of its DE, FE and BA channels (of one length).
    units : {'m/s^2', 'g'}, optional
        Units of the samples, replacing the file's (needed for a ``.wav`` or
        a bare array, whose units are otherwise ``'unknown'``).

    Returns
    -------
    Recording

    Raises
    ------
    InputError
        Missing or unreadable file, unknown extension, missing sample
        rate, unknown channel, bad numbers, unknown bearing preset.
    """
    if not str(path).strip():
        msg = 'empty path: name a recording file or a bag folder'
        raise InputError(msg)
    p = pathlib.Path(path)
    if units is not None and units not in UNITS:
        msg = f'--units must be one of {", ".join(UNITS)} (got {units!r})'
        raise InputError(msg)
    fs_hz = _positive_or_none('--fs', fs_hz)
    rpm = _positive_or_none('--rpm', rpm)
    if rpm is not None and rpm > 100000.0:
        msg = f'--rpm must be at most 100000 rev/min (got {rpm:g})'
        raise InputError(msg)
    if bearing is not None:
        try:
            preset = bearing_preset(bearing).name
        except ValueError as exc:
            raise InputError(str(exc)) from None
    else:
        preset = None
    if p.is_dir():
        # A killed recorder leaves .mcap files without metadata.yaml: the bag
        # reader says so and points to `bag repair`.
        if not (p / 'metadata.yaml').is_file() and not any(p.glob('*.mcap')):
            msg = f'{p}: a directory without metadata.yaml is not a bag (nor .mcap files)'
            raise InputError(msg)
        from bearing_monitor.bag.reader import read_recording
        rec = read_recording(p)
        data, names = _pick(np.asarray(rec.data, dtype=np.float64),
                            tuple(rec.channel_names), channel, p)
        bearings = {k: dict(v, channels=[c for c in v.get('channels', []) if c in names])
                    for k, v in (rec.bearings or {}).items()}
        bearings = {k: v for k, v in bearings.items() if v['channels']}
        if preset is not None:
            bearings = {k: dict(v, preset=preset) for k, v in bearings.items()} or \
                {'bearing': {'preset': preset, 'channels': list(names)}}
        shaft = rpm / 60.0 if rpm else rec.shaft_hz
        return Recording(data=data, fs_hz=float(fs_hz or rec.fs_hz), channel_names=names,
                         units=units or rec.units, shaft_hz=shaft, bearings=bearings,
                         source=str(p))
    if not p.is_file():
        msg = f'{p}: no such file'
        raise InputError(msg)
    ext = p.suffix.lower()
    override, units = units, 'g'
    shaft: float | None = None
    bearings: dict[str, dict] = {}
    if ext == '.mat':
        data, names, shaft, bearings = _load_mat(p, channel)
        fs = fs_hz or CWRU_FS_HZ
    elif ext in ('.csv', '.txt', '') or re.fullmatch(r'\.\d+', ext):
        # IMS files are named like 2004.02.12.10.32.39: their "extension" is digits.
        data, names = _load_text(p, channel)
        if fs_hz is None:
            msg = f'{p}: delimited text does not give the sample rate: pass --fs HZ'
            raise InputError(msg)
        fs = fs_hz
    elif ext == '.wav':
        import scipy.io.wavfile
        try:
            with warnings.catch_warnings():
                # scipy only warns on a truncated file (WavFileWarning): refuse it
                warnings.simplefilter('error', scipy.io.wavfile.WavFileWarning)
                rate, raw = scipy.io.wavfile.read(str(p))
        except (ValueError, OSError, scipy.io.wavfile.WavFileWarning) as exc:
            msg = f'{p}: not a readable WAV file ({exc})'
            raise InputError(msg) from None
        arr = np.asarray(raw)
        if np.issubdtype(arr.dtype, np.integer):
            info = np.iinfo(arr.dtype)
            arr = (arr.astype(np.float64) - (info.max + info.min + 1) / 2) / (info.max + 1
                                                                                - info.min) * 2
        arr = np.atleast_2d(arr.astype(np.float64).T) if arr.ndim > 1 else arr[None, :]
        data, names = _pick(arr, tuple(str(i) for i in range(arr.shape[0])), channel, p)
        fs = fs_hz or float(rate)
        units = 'unknown'
    elif ext in ('.npy', '.npz'):
        try:
            loaded = np.load(p, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            msg = f'{p}: not a readable NumPy file ({exc or "empty file"})'
            raise InputError(msg) from None
        meta: dict = {}
        if isinstance(loaded, np.ndarray):
            arr = loaded
        else:
            with loaded:
                arrays = {k: loaded[k] for k in loaded.keys()}
            arr, meta = _npz_samples(p, arrays)
        if arr.dtype.kind not in 'biuf' or arr.ndim not in (1, 2):
            kind = ' (complex samples are not supported)' if arr.dtype.kind == 'c' else ''
            msg = f'{p}: need a 1-D or 2-D real array (got {arr.dtype} {arr.shape}){kind}'
            raise InputError(msg)
        if arr.size == 0:
            msg = f'{p}: the array holds no samples (shape {arr.shape})'
            raise InputError(msg)
        arr = np.atleast_2d(arr.astype(np.float64))
        if arr.shape[0] > arr.shape[1]:
            arr = arr.T
        default = tuple(str(i) for i in range(arr.shape[0]))
        names_meta = tuple(str(s) for s in np.atleast_1d(meta['channel_names'])) \
            if 'channel_names' in meta else default
        data, names = _pick(arr, names_meta if len(names_meta) == arr.shape[0] else default,
                            channel, p)
        fs = fs_hz or (_npz_number(p, meta, 'fs_hz') if 'fs_hz' in meta else None)
        if fs is None:
            msg = f'{p}: the array does not give the sample rate: pass --fs HZ'
            raise InputError(msg)
        if 'shaft_hz' in meta:
            shaft = _npz_number(p, meta, 'shaft_hz')
        elif 'rpm' in meta:
            shaft = _npz_number(p, meta, 'rpm') / 60.0
        units = str(meta['units']) if 'units' in meta else 'unknown'
    else:
        msg = (f'{p}: unknown file type {ext!r} (use .mat, .csv, .txt, .wav, .npy, .npz, '
               'a text file without extension, or a bag directory)')
        raise InputError(msg)
    if data.shape[1] < 2:
        msg = f'{p}: only {data.shape[1]} sample(s)'
        raise InputError(msg)
    if rpm is not None:
        shaft = rpm / 60.0
    if preset is not None:
        bearings = {'bearing': {'preset': preset, 'channels': list(names)}}
    elif not bearings:
        bearings = {'bearing': {'preset': None, 'channels': list(names)}}
    return Recording(data=np.ascontiguousarray(data), fs_hz=float(fs), channel_names=names,
                     units=override or units, shaft_hz=shaft, bearings=bearings, source=str(p))
