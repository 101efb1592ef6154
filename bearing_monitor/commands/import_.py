"""``bearing-monitor import PATH OUT``: turn a real recording into a bag.

The recording (CWRU ``.mat``, ``.csv``/``.txt``, ``.wav``, ``.npy``/``.npz``) is
read with :func:`bearing_monitor.recording.load_recording` and written on the
node set's topics: ``/bearing/accel`` blocks in m/s^2 (recordings in g are
converted with g = 9.80665 m/s^2), ``/bearing/rig`` (sample rate, shaft speed,
bearings and channels of the recording) at 1 Hz. Stamps are deterministic,
counted from the sample index from :data:`IMPORT_EPOCH_NS`, so importing the
same file twice gives the same bag; ``play`` then publishes it at the
recording's own pace.
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import shutil
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from bearing_monitor.errors import ConfigError, InputError

#: Bag time of the first sample of an imported or generated recording
#: (2023-11-14T22:13:20Z): fixed, so that bags regenerate identically.
IMPORT_EPOCH_NS = 1_700_000_000_000_000_000
STANDARD_GRAVITY = 9.80665


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bearing-monitor import``."""
    parser.add_argument('path', metavar='PATH', help='recording (.mat .csv .txt .wav .npy .npz)')
    parser.add_argument('out', metavar='OUT', help='bag folder to create (must not exist)')
    parser.add_argument('--fs', type=float, metavar='HZ',
                        help='sample rate, when the file lacks it')
    parser.add_argument('--rpm', type=float, metavar='RPM',
                        help='shaft speed, when the file lacks it')
    parser.add_argument('--bearing', metavar='PRESET', help='bearing preset (6205, 6206 ...)')
    parser.add_argument('--units', choices=('m/s^2', 'g'), default=None,
                        help="units of the samples, replacing the file's (needed for a .wav "
                             'or a bare .npy/.npz array)')
    parser.add_argument('--channels', nargs='+', metavar='NAME',
                        help='channels to keep (default: all; DE for a CWRU .mat, which '
                             'also has FE (fan end, 6203) and BA)')
    parser.add_argument('--block-samples', type=int, metavar='N',
                        help='samples per /bearing/accel block (default: 0.1 s worth)')
    parser.add_argument('--compression', choices=('zstd', 'none'), default='zstd')


def _mat_channels(args: argparse.Namespace) -> str | None:
    """``'*'`` (every channel) for a .mat imported with --channels, else None (DE)."""
    return '*' if args.channels and pathlib.Path(args.path).suffix.lower() == '.mat' else None


def _select(rec, channels: Sequence[str] | None):
    if not channels:
        return rec.data, tuple(rec.channel_names)
    missing = [c for c in channels if c not in rec.channel_names]
    if missing:
        msg = (f'--channels {missing} not in {rec.source} (channels: '
               f'{", ".join(rec.channel_names)})')
        raise InputError(msg)
    index = [rec.channel_names.index(c) for c in channels]
    return rec.data[index], tuple(channels)


def write_stream_bag(out: str | os.PathLike, data: np.ndarray, *, fs_hz: float,
                     channel_names: Sequence[str], rig: dict, truth: dict | None = None,
                     block_samples: int | None = None, compression: str = 'zstd',
                     start_ns: int = IMPORT_EPOCH_NS) -> pathlib.Path:
    """Write (C, N) m/s^2 samples as a bag on the node set's topics.

    Parameters
    ----------
    out
        Bag folder to create.
    data
        Samples, m/s^2, shape (C, N).
    fs_hz
        Sample rate, Hz.
    channel_names
        C channel names.
    rig
        ``/bearing/rig`` payload (validated by ``RigInfo``).
    truth
        ``/bearing/truth`` payload (simulator ground truth) or None.
    block_samples
        Samples per block (default ``round(fs_hz / 10)``: 0.1 s); the last
        block holds the remainder.
    compression
        ``'zstd'`` or ``'none'``.
    start_ns
        Bag time of sample 0, ns. Block k (samples ``kB..(k+1)B-1``) is stamped
        and logged at the time of its last sample, ``start_ns + ((k+1)B - 1)/fs``;
        rig (and truth) are written at ``start_ns`` and every second after.

    Returns
    -------
    pathlib.Path
        The bag folder.
    """
    from bearing_monitor import msgs
    from bearing_monitor.bag.writer import BagWriter

    data = np.asarray(data, dtype=np.float64)
    n_total = data.shape[1]
    block = int(block_samples or max(1, round(fs_hz / 10.0)))
    if block < 1:
        msg = f'block_samples must be >= 1 (got {block})'
        raise ConfigError(msg)
    if n_total < 1:
        msg = 'recording has no samples'
        raise InputError(msg)
    bad = ~np.isfinite(data)
    if bad.any():
        ch, i = np.argwhere(bad)[0]
        msg = (f'{int(bad.sum())} non-finite sample(s), the first in channel '
               f'{channel_names[ch]!r} at sample {i} ({data[ch, i]}): a bag block may not '
               'carry NaN or Inf')
        raise InputError(msg)
    rig_msg = msgs.rig_to_msg(rig)
    truth_msg = msgs.truth_to_msg(truth) if truth is not None else None
    writer = BagWriter(out, compression=compression)
    try:
        _write_blocks(writer, data, fs_hz=fs_hz, channel_names=channel_names, rig_msg=rig_msg,
                      truth_msg=truth_msg, block=block, start_ns=start_ns)
    except BaseException:
        # nothing half-written may look like a bag: the folder is new (BagWriter
        # refuses an existing one), so it goes
        writer.close()
        shutil.rmtree(out, ignore_errors=True)
        raise
    writer.close()
    return pathlib.Path(out)


def _write_blocks(bag: Any, data: npt.NDArray[np.float64], *, fs_hz: float,
                  channel_names: Sequence[str], rig_msg: Any, truth_msg: Any, block: int,
                  start_ns: int) -> None:
    """The topics and messages of :func:`write_stream_bag` into an open BagWriter."""
    from bearing_monitor import msgs
    from bearing_monitor.bag.writer import qos_profile

    n_total = data.shape[1]
    stream_qos = [qos_profile()]
    latched = [qos_profile(durability='transient_local')]
    bag.add_topic(msgs.RIG_TOPIC, msgs.TOPIC_TYPES[msgs.RIG_TOPIC], qos_profiles=latched)
    if truth_msg is not None:
        bag.add_topic(msgs.TRUTH_TOPIC, msgs.TOPIC_TYPES[msgs.TRUTH_TOPIC],
                      qos_profiles=stream_qos)
    bag.add_topic(msgs.ACCEL_TOPIC, msgs.TOPIC_TYPES[msgs.ACCEL_TOPIC], qos_profiles=stream_qos)
    next_meta_ns = start_ns
    # The last block may be shorter: every sample of the recording is kept.
    for k in range(-(-n_total // block)):
        end = min((k + 1) * block, n_total)
        stamp = start_ns + int(round((end - 1) / fs_hz * 1e9))
        while next_meta_ns <= stamp:
            bag.write(msgs.RIG_TOPIC, next_meta_ns, canonical_cdr(rig_msg))
            if truth_msg is not None:
                bag.write(msgs.TRUTH_TOPIC, next_meta_ns, canonical_cdr(truth_msg))
            next_meta_ns += 1_000_000_000
        chunk = data[:, k * block:end]
        accel = msgs.accel_to_msg(chunk, fs_hz=fs_hz, channel_names=channel_names, seq=k,
                                  stamp_ns=stamp)
        bag.write(msgs.ACCEL_TOPIC, stamp, canonical_cdr(accel))


def canonical_cdr(msg) -> bytes:
    """CDR bytes of an rclpy message with zeroed alignment padding.

    Fast CDR leaves padding bytes uninitialised, so the same message could
    serialize to different bytes; re-encoding through rosbags gives
    reproducible bags.
    """
    from rclpy.serialization import serialize_message

    from bearing_monitor.bag.reader import _typestore

    msgtype = type(msg).__module__.split('.')[0] + '/msg/' + type(msg).__name__
    store = _typestore()
    return bytes(store.serialize_cdr(store.deserialize_cdr(serialize_message(msg), msgtype),
                                     msgtype))


def run(args: argparse.Namespace) -> int:
    """Import the recording; prints what was written; returns 0."""
    from bearing_monitor.recording import load_recording

    if args.block_samples is not None and args.block_samples < 1:
        msg = f'--block-samples must be >= 1 (got {args.block_samples})'
        raise ConfigError(msg)
    rec = load_recording(args.path, fs_hz=args.fs, rpm=args.rpm, bearing=args.bearing,
                         units=args.units, channel=_mat_channels(args))
    if rec.shaft_hz is None or not math.isfinite(rec.shaft_hz):
        msg = f'{args.path}: no shaft speed in the file; give it with --rpm'
        raise InputError(msg)
    data, names = _select(rec, args.channels)
    if rec.units == 'g':
        data = data * STANDARD_GRAVITY
    elif rec.units != 'm/s^2':
        msg = (f'{args.path}: units {rec.units!r} cannot be converted to m/s^2: pass '
               '--units m/s^2 or --units g')
        raise InputError(msg)
    bearings = {}
    for name, spec in rec.bearings.items():
        chans = [c for c in spec.get('channels', ()) if c in names]
        if chans:
            bearings[name] = {'preset': spec['preset'], 'channels': chans}
    if not bearings:
        msg = (f'{args.path}: none of the kept channels {list(names)} belongs to a bearing '
               f'of the recording ({rec.bearings}); give --bearing or other --channels')
        raise InputError(msg)
    rig = {'shaft_hz': rec.shaft_hz, 'sample_rate_hz': rec.fs_hz, 'channels': list(names),
           'units': 'm/s^2', 'bearings': bearings, 'source': os.path.basename(str(rec.source))}
    try:
        out = write_stream_bag(args.out, data, fs_hz=rec.fs_hz, channel_names=names, rig=rig,
                               block_samples=args.block_samples, compression=args.compression)
    except InputError as exc:
        raise InputError(f'{args.path}: {exc}') from None
    seconds = data.shape[1] / rec.fs_hz
    presets = ', '.join(f'{k}={v["preset"]}' for k, v in bearings.items())
    print(f'import: {args.path} -> {out}: {len(names)} channel(s) {",".join(names)}, '
          f'{rec.fs_hz:g} Hz, {seconds:.2f} s, shaft {rec.shaft_hz:.3f} Hz, '
          f'bearings {presets}')
    return 0
