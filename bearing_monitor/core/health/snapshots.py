"""Readers of run-to-failure snapshot records: PRONOSTIA CSV folders and the shared npz.

Two layouts of the same data (the PRONOSTIA platform, FEMTO-ST; Nectoux et
al., IEEE PHM 2012):

* the layout the IEEE PHM 2012 challenge published: one folder per bearing,
  one ``acc_NNNNN.csv`` per 0.1 s snapshot (2560 rows at 25.6 kHz), columns
  hour, minute, second, microsecond, then one acceleration column per
  channel in g (horizontal, vertical); ``,`` or ``;`` separated;
* the project's ``BearingX_Y.npz`` (``../shared/data/README.md``): ``acc_mg``
  int32 (snapshots x samples x channels, milli-g), ``acc_file``, ``t_s``,
  ``fs_hz``, ``rpm``, ``load_n``, ``channels``.

Both give a :class:`Snapshots`: samples in g, channel-major ``(n, C, N)``.
Every defect of the input raises :class:`~bearing_monitor.errors.InputError`
with one line naming the file and the problem.
"""

from __future__ import annotations

import io
import math
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from bearing_monitor.errors import InputError

__all__ = ['PRONOSTIA_FS_HZ', 'Snapshots', 'read_csv_folder', 'read_npz', 'read_snapshots']

#: Sample rate of the PRONOSTIA accelerometers, Hz.
PRONOSTIA_FS_HZ = 25600.0
#: Channel names of the PRONOSTIA accelerometer files, in column order.
PRONOSTIA_CHANNELS = ('horizontal', 'vertical')

_ACC_NAME = re.compile(r'^acc_(\d+)\.csv$', re.IGNORECASE)
_DAY_S = 86400.0
#: A step back in time of more than this is a midnight wrap, of less an error, s.
_WRAP_MIN_S = _DAY_S / 2.0
_TIME_COLUMNS = 4


@dataclass(frozen=True)
class Snapshots:
    """Snapshots of one bearing's record.

    Attributes
    ----------
    x : ndarray, shape (n, C, N)
        Acceleration, g, channel-major.
    t_s : ndarray, shape (n,)
        Time of each snapshot's first sample from the first snapshot, s
        (strictly increasing).
    fs_hz : float
        Sample rate, Hz.
    channels : tuple of str
        C channel names.
    file_ids : ndarray of int, shape (n,)
        Original file number of each snapshot (``acc_NNNNN.csv``).
    rpm : float or None
        Shaft speed, rpm, when the record states it.
    source : str
        Path the snapshots were read from.
    """

    x: npt.NDArray[np.float64]
    t_s: npt.NDArray[np.float64]
    fs_hz: float
    channels: tuple[str, ...]
    file_ids: npt.NDArray[np.int64]
    rpm: float | None = None
    source: str = ''

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def shaft_hz(self) -> float | None:
        """Shaft speed, Hz (None when unknown)."""
        return None if self.rpm is None else self.rpm / 60.0

    def take(self, index: slice | npt.NDArray[np.integer] | npt.NDArray[np.bool_]) -> Snapshots:
        """The snapshots at ``index`` (an integer array, slice or boolean mask)."""
        idx = np.arange(len(self))[index]
        return Snapshots(self.x[idx], self.t_s[idx], self.fs_hz, self.channels,
                         self.file_ids[idx], self.rpm, self.source)


def _parse_acc_csv(path: Path) -> npt.NDArray[np.float64]:
    """Rows x columns of one original file; InputError naming the file on any defect."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        msg = f'{path}: cannot read ({exc.strerror or exc})'
        raise InputError(msg) from None
    if not data.strip():
        msg = f'{path}: empty file'
        raise InputError(msg)
    # The challenge published some bearings with ';' separators: one parser for both.
    try:
        rows = np.loadtxt(io.BytesIO(data.replace(b';', b',')), delimiter=',',
                          dtype=np.float64, ndmin=2, comments=None)
    except ValueError as exc:
        reason = str(exc).split('; use `usecols`')[0]
        msg = f'{path}: malformed CSV ({reason})'
        raise InputError(msg) from None
    bad = ~np.isfinite(rows)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        msg = f'{path}: non-finite value at line {r + 1}, column {c + 1}'
        raise InputError(msg)
    if rows.shape[1] < _TIME_COLUMNS + 1:
        msg = (f'{path}: {rows.shape[1]} columns, need hour, minute, second, '
               'microsecond and at least one acceleration column')
        raise InputError(msg)
    return rows


def _row_time_s(rows: npt.NDArray[np.float64], path: Path) -> float:
    h, m, s, us = (float(v) for v in rows[0, :_TIME_COLUMNS])
    if not (0 <= h < 24 and 0 <= m < 60 and 0 <= s < 61 and 0 <= us < 1e6):
        msg = (f'{path}: time columns out of range on line 1 (hour {h:g}, minute {m:g}, '
               f'second {s:g}, microsecond {us:g})')
        raise InputError(msg)
    return h * 3600.0 + m * 60.0 + s + us * 1e-6


def _acc_files(folder: Path) -> list[tuple[int, Path]]:
    if not folder.is_dir():
        msg = f'{folder}: not a folder'
        raise InputError(msg)
    found: dict[int, Path] = {}
    for path in folder.iterdir():
        match = _ACC_NAME.match(path.name)
        if match is None:
            continue
        number = int(match.group(1))
        if number in found:
            msg = f'{path}: duplicate of {found[number].name} (same file number {number})'
            raise InputError(msg)
        found[number] = path
    if not found:
        msg = f'{folder}: no acc_NNNNN.csv files'
        raise InputError(msg)
    return sorted(found.items())


def read_csv_folder(folder: str | Path, *, fs_hz: float = PRONOSTIA_FS_HZ,
                    channels: tuple[str, ...] = PRONOSTIA_CHANNELS,
                    rpm: float | None = None,
                    progress: Callable[[str], None] | None = None) -> Snapshots:
    """Read a folder of original PRONOSTIA ``acc_NNNNN.csv`` files.

    Parameters
    ----------
    folder : str or Path
        Folder holding the files (other files, e.g. ``temp_*.csv``, are ignored).
    fs_hz : float
        Sample rate, Hz (the files do not state it; PRONOSTIA: 25.6 kHz).
    channels : tuple of str
        Names of the acceleration columns, in order; when the files hold a
        different number of them, they are named ``ch0``, ``ch1``, ...
    rpm : float, optional
        Shaft speed, rpm (not in the files).
    progress : callable, optional
        Called with a short text every 200 files.

    Returns
    -------
    Snapshots
        In file-number order; ``t_s`` from the hour/minute/second/microsecond
        columns of each file's first row, relative to the first file, with
        midnight wraps unrolled.

    Raises
    ------
    InputError
        No files, an unreadable or malformed file (non-numeric cell, rows of
        unequal length, a truncated last row), a file whose row or channel
        count differs from the first file's, a duplicate file number, two
        files at the same time or a file earlier than the one before it.
    """
    folder = Path(folder)
    files = _acc_files(folder)
    first_rows = _parse_acc_csv(files[0][1])
    n_rows, n_cols = first_rows.shape
    n_ch = n_cols - _TIME_COLUMNS
    names = tuple(channels) if len(channels) == n_ch else tuple(f'ch{i}' for i in range(n_ch))
    x = np.empty((len(files), n_ch, n_rows))
    clock = np.empty(len(files))
    ref = files[0][1].name
    for i, (_, path) in enumerate(files):
        rows = first_rows if i == 0 else _parse_acc_csv(path)
        if rows.shape[1] != n_cols:
            msg = (f'{path}: {rows.shape[1] - _TIME_COLUMNS} acceleration columns, '
                   f'{ref} has {n_ch}')
            raise InputError(msg)
        if rows.shape[0] != n_rows:
            msg = f'{path}: {rows.shape[0]} rows, {ref} has {n_rows} (truncated or padded file)'
            raise InputError(msg)
        x[i] = rows[:, _TIME_COLUMNS:].T
        clock[i] = _row_time_s(rows, path)
        if progress is not None and (i + 1) % 200 == 0:
            progress(f'read {i + 1}/{len(files)} files')
    t_s = _unwrap_clock(clock, [p for _, p in files])
    return Snapshots(x=x, t_s=t_s, fs_hz=float(fs_hz), channels=names,
                     file_ids=np.array([k for k, _ in files], dtype=np.int64),
                     rpm=None if rpm is None else float(rpm), source=str(folder))


def _unwrap_clock(clock: npt.NDArray[np.float64], paths: list[Path]) -> npt.NDArray[np.float64]:
    """Times of day -> seconds from the first file, adding a day at each midnight."""
    t = np.zeros_like(clock)
    for i in range(1, clock.size):
        step = clock[i] - clock[i - 1]
        if step < -_WRAP_MIN_S:
            step += _DAY_S
        if step == 0.0:
            msg = f'{paths[i]}: same time as {paths[i - 1].name} (duplicate snapshot)'
            raise InputError(msg)
        if step < 0.0:
            msg = (f'{paths[i]}: time {_hms(clock[i])} is {-step:.3f} s before '
                   f'{paths[i - 1].name} ({_hms(clock[i - 1])}): files out of time order')
            raise InputError(msg)
        t[i] = t[i - 1] + step
    return t


def _hms(seconds: float) -> str:
    h, rest = divmod(seconds, 3600.0)
    m, s = divmod(rest, 60.0)
    return f'{int(h):02d}:{int(m):02d}:{s:06.3f}'


_NPZ_KEYS = ('acc_mg', 'acc_file', 't_s', 'fs_hz', 'channels')


def read_npz(path: str | Path) -> Snapshots:
    """Read the shared ``BearingX_Y.npz`` layout (``../shared/data/README.md``).

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file: ``acc_mg`` int32 (n, N, C) milli-g, ``acc_file``
        (n,), ``t_s`` (n,), ``fs_hz``, ``channels`` (C,), optional ``rpm``.

    Returns
    -------
    Snapshots
        Samples converted to g, channel-major.

    Raises
    ------
    InputError
        Unreadable file, a missing key, inconsistent shapes, non-finite or
        non-increasing times, duplicate file numbers.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _NPZ_KEYS if k not in z.files]
            if missing:
                msg = f'{path}: missing arrays {missing} (have {sorted(z.files)})'
                raise InputError(msg)
            acc = np.asarray(z['acc_mg'])
            files = np.asarray(z['acc_file'])
            t_s = np.asarray(z['t_s'], dtype=np.float64)
            fs_hz = float(z['fs_hz'])
            channels = tuple(str(c) for c in np.atleast_1d(z['channels']))
            rpm = float(z['rpm']) if 'rpm' in z.files else None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        if isinstance(exc, InputError):
            raise
        msg = f'{path}: not a readable npz file ({exc})'
        raise InputError(msg) from None
    if acc.ndim != 3 or acc.shape[2] != len(channels):
        msg = (f'{path}: acc_mg must have shape (snapshots, samples, {len(channels)} channels) '
               f'(got {acc.shape})')
        raise InputError(msg)
    n = acc.shape[0]
    if files.shape != (n,) or t_s.shape != (n,):
        msg = (f'{path}: acc_file {files.shape} and t_s {t_s.shape} must have one entry per '
               f'snapshot ({n})')
        raise InputError(msg)
    if not math.isfinite(fs_hz) or fs_hz <= 0:
        msg = f'{path}: fs_hz must be finite and > 0 (got {fs_hz!r})'
        raise InputError(msg)
    if not np.all(np.isfinite(t_s)) or np.any(np.diff(t_s) <= 0):
        msg = f'{path}: t_s must be finite and strictly increasing'
        raise InputError(msg)
    if np.unique(files).size != n:
        msg = f'{path}: acc_file holds duplicate file numbers'
        raise InputError(msg)
    x = np.ascontiguousarray(np.transpose(acc, (0, 2, 1)), dtype=np.float64) * 1e-3
    return Snapshots(x=x, t_s=t_s - t_s[0], fs_hz=fs_hz, channels=channels,
                     file_ids=files.astype(np.int64), rpm=rpm, source=str(path))


def read_snapshots(source: str | Path, **options: object) -> Snapshots:
    """:func:`read_npz` for a ``.npz`` file, :func:`read_csv_folder` for a folder.

    ``options`` go to :func:`read_csv_folder` (``fs_hz``, ``channels``, ``rpm``).
    """
    source = Path(source)
    if source.is_dir():
        return read_csv_folder(source, **options)  # type: ignore[arg-type]
    if source.suffix.lower() == '.npz':
        if options:
            msg = f'{source}: options {sorted(options)} apply to CSV folders only'
            raise InputError(msg)
        return read_npz(source)
    msg = f'{source}: neither a folder of acc_NNNNN.csv files nor a .npz file'
    raise InputError(msg)
